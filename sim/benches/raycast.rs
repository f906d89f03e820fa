//! Ray-cast throughput: a full two-LiDAR scan (2 × 360 beams) in the `rough-triple-s`
//! tunnel (≥ 100k triangles), from poses spread along the axis. Goal: ≤ 0.3 ms per scan on
//! one core.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tunnel_sim::lidar::{LidarPair, empty_scan_sample};
use tunnel_sim::scenario::Scenario;
use tunnel_sim::world::World;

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
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut i = 0usize;
    c.bench_function(&format!("two_lidar_scan_720_beams_{triangles}_tris"), |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            lidars.cast(&world, &poses[i], 0, i as u64, &mut rng, &mut scan);
            std::hint::black_box(&scan);
        })
    });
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
