//! Ray-cast throughput: a full two-LiDAR scan (2 × 360 beams) in the `rough-triple-s`
//! tunnel (≥ 100k triangles). Goal: ≤ 0.3 ms per scan on one core.
//!
//! - `two_lidar_scan_720_beams_*`: poses spread along the whole axis with random offsets
//!   and attitudes, consecutive scans unrelated (no frame-to-frame coherence).
//! - `two_lidar_scan_720_beams_trajectory_60hz_4mps_*`: consecutive 60 Hz scans of a
//!   flight along the axis at 4 m/s with small lateral sway and attitude changes (what the
//!   closed loop does).
//! - `*_reference_per_ray_cast`: the same scans cast beam by beam with
//!   [`World::cast_ray_f32`] (parry3d's `TriMesh::cast_local_ray`, what `LidarPair::cast`
//!   did before it shared a `RayFan` per LiDAR), same noise draws: the before/after pair in
//!   one run, under the same machine load.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use tunnel_ipc::ScanSample;
use tunnel_sim::lidar::{Lidar, LidarPair, empty_scan_sample};
use tunnel_sim::scenario::Scenario;
use tunnel_sim::world::{World, to_parry};

/// One LiDAR's scan with the reference per-ray cast (the pre-`RayFan` inner loop).
fn reference_scan(
    lidar: &Lidar,
    world: &World,
    pose: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
    out: &mut [f32],
) {
    let c = lidar.model();
    let o = to_parry(&(pose * nalgebra::Point3::from(c.geometry.mount_offset_m)).coords);
    let rot = pose.rotation.to_rotation_matrix();
    let (min, max) = (c.geometry.range_min_m as f32, c.geometry.range_max_m as f32);
    let sigma = c.range_noise_sigma_m as f32;
    for (i, r_out) in out.iter_mut().enumerate().take(c.geometry.beams()) {
        let dir = to_parry(&(rot * nalgebra::Vector3::from(c.geometry.beam_direction(i))));
        let mut r = world.cast_ray_f32(o, dir, max).unwrap_or(f32::NAN);
        if sigma > 0.0 {
            r += sigma * rng.sample::<f32, _>(StandardNormal);
        }
        *r_out = if r >= min && r <= max { r } else { f32::NAN };
    }
}

fn reference_pair(
    lidars: &LidarPair,
    world: &World,
    pose: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
    scan: &mut ScanSample,
) {
    scan.top.geometry.beam_count = lidars.top.model().geometry.beam_count;
    scan.bottom.geometry.beam_count = lidars.bottom.model().geometry.beam_count;
    reference_scan(&lidars.top, world, pose, rng, &mut scan.top.ranges_m);
    reference_scan(&lidars.bottom, world, pose, rng, &mut scan.bottom.ranges_m);
}

fn poses(world: &World, n: usize) -> Vec<Isometry3<f64>> {
    let axis = world.axis().expect("generated tunnel has an axis");
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    (0..n)
        .map(|i| {
            let s = 5.0 + (axis.length_m() - 10.0) * i as f64 / n as f64;
            let base = axis.pose_at(s);
            let offset = base.rotation
                * nalgebra::Vector3::new(
                    0.0,
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                );
            let tilt = UnitQuaternion::from_euler_angles(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.5..0.5),
            );
            Isometry3::from_parts(
                Translation3::from(base.translation.vector + offset),
                base.rotation * tilt,
            )
        })
        .collect()
}

/// Consecutive 60 Hz poses along the axis at 4 m/s: lateral and vertical sway of ±0.3 m
/// and ±0.15 m, roll and pitch of a few degrees, yaw ±6° about the axis heading (smooth
/// sinusoids, as the closed loop flies).
fn trajectory(world: &World) -> Vec<Isometry3<f64>> {
    let axis = world.axis().expect("generated tunnel has an axis");
    let dt_s = 1.0 / 60.0;
    let n = ((axis.length_m() - 10.0) / (4.0 * dt_s)) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 * dt_s;
            let base = axis.pose_at(5.0 + 4.0 * t);
            let offset = base.rotation
                * nalgebra::Vector3::new(0.0, 0.3 * (0.4 * t).sin(), 0.15 * (0.7 * t).sin());
            let tilt = UnitQuaternion::from_euler_angles(
                0.05 * (1.3 * t).sin(),
                0.08 + 0.04 * (0.9 * t).sin(),
                0.1 * (0.5 * t).sin(),
            );
            Isometry3::from_parts(
                Translation3::from(base.translation.vector + offset),
                base.rotation * tilt,
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let scenario = Scenario::by_name("rough-triple-s").expect("preset exists");
    let tunnel = scenario.generate().expect("preset generates");
    let world = World::from_tunnel(&tunnel).expect("valid mesh");
    let triangles = tunnel.mesh.triangles.len();
    assert!(
        triangles >= 100_000,
        "bench mesh has only {triangles} triangles"
    );
    let lidars = LidarPair::paper_default();
    let poses = poses(&world, 256);
    let mut scan = empty_scan_sample();
    // The reference loop below does the same work: same ranges, same noise draws.
    let mut check = empty_scan_sample();
    for pose in poses.iter().step_by(16) {
        lidars.cast(
            &world,
            pose,
            0,
            0,
            &mut ChaCha8Rng::seed_from_u64(2),
            &mut scan,
        );
        reference_pair(
            &lidars,
            &world,
            pose,
            &mut ChaCha8Rng::seed_from_u64(2),
            &mut check,
        );
        let bits = |s: &ScanSample| -> Vec<u32> {
            s.top
                .ranges()
                .iter()
                .chain(s.bottom.ranges())
                .map(|r| r.to_bits())
                .collect()
        };
        assert_eq!(bits(&scan), bits(&check), "reference scan differs");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut i = 0usize;
    c.bench_function(&format!("two_lidar_scan_720_beams_{triangles}_tris"), |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            lidars.cast(&world, &poses[i], 0, i as u64, &mut rng, &mut scan);
            std::hint::black_box(&scan);
        })
    });
    c.bench_function(
        &format!("two_lidar_scan_720_beams_{triangles}_tris_reference_per_ray_cast"),
        |b| {
            b.iter(|| {
                i = (i + 1) % poses.len();
                reference_pair(&lidars, &world, &poses[i], &mut rng, &mut scan);
                std::hint::black_box(&scan);
            })
        },
    );
    let flight = trajectory(&world);
    let mut k = 0usize;
    c.bench_function(
        &format!("two_lidar_scan_720_beams_trajectory_60hz_4mps_{triangles}_tris"),
        |b| {
            b.iter(|| {
                k = (k + 1) % flight.len();
                lidars.cast(&world, &flight[k], 0, k as u64, &mut rng, &mut scan);
                std::hint::black_box(&scan);
            })
        },
    );
    c.bench_function(
        &format!(
            "two_lidar_scan_720_beams_trajectory_60hz_4mps_{triangles}_tris_reference_per_ray_cast"
        ),
        |b| {
            b.iter(|| {
                k = (k + 1) % flight.len();
                reference_pair(&lidars, &world, &flight[k], &mut rng, &mut scan);
                std::hint::black_box(&scan);
            })
        },
    );
    let hokuyo = LidarPair::hokuyo_ust10lx();
    c.bench_function(
        &format!("two_hokuyo_scan_2162_beams_{triangles}_tris"),
        |b| {
            b.iter(|| {
                i = (i + 1) % poses.len();
                hokuyo.cast(&world, &poses[i], 0, i as u64, &mut rng, &mut scan);
                std::hint::black_box(&scan);
            })
        },
    );
    c.bench_function("clearance_query", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            std::hint::black_box(world.clearance(&poses[i].translation.vector.into()))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
