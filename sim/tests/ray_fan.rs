//! The shared-origin ray cast ([`World::ray_fan`], used by every LiDAR scan) gives the
//! same ranges, bit for bit, as the reference per-ray cast ([`World::cast_ray_f32`]): over a
//! long 60 Hz flight through a rough tunnel, after teleports, from poses on vertex rings
//! (edge retries), near and outside the wall, and out of open tunnel ends (misses).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::query::{Ray, RayCast};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tunnel_sim::lidar::{LidarModel, LidarPair, empty_scan_sample};
use tunnel_sim::mesh::Mesh;
use tunnel_sim::tunnel::{SectionShape, Shape, Tunnel, TunnelSpec, generate};
use tunnel_sim::world::{World, to_parry};

fn rough_tunnel(cap_ends: bool) -> Tunnel {
    let mut spec = TunnelSpec::new(Shape::TripleS);
    spec.length_m = 120.0;
    spec.radius_m = 2.5;
    spec.roughness = 0.4;
    spec.seed = 5;
    spec.cap_ends = cap_ends;
    generate(&spec).unwrap()
}

/// Hits, misses and disagreements of the fan against the reference, both LiDARs.
#[derive(Debug, Default)]
struct Tally {
    hits: usize,
    misses: usize,
    /// Hits found only by the retry from the nudged origin (the exact origin slipped
    /// through an edge).
    retried: usize,
    mismatches: Vec<(usize, usize, Option<f32>, Option<f32>)>,
}

fn compare(world: &World, pose: &Isometry3<f64>, k: usize, tally: &mut Tally) {
    for c in [LidarModel::default_top(), LidarModel::default_bottom()] {
        let o = to_parry(&(pose * Point3::from(c.geometry.mount_offset_m)).coords);
        let fan = world.ray_fan(o);
        assert!(fan.is_complete(), "cut overflow at pose {k}");
        let max = c.geometry.range_max_m as f32;
        for i in 0..c.geometry.beams() {
            let d = to_parry(&(pose.rotation * Vector3::from(c.geometry.beam_direction(i))));
            let (got, want) = (fan.cast(d, max), world.cast_ray_f32(o, d, max));
            if got.map(f32::to_bits) != want.map(f32::to_bits) {
                tally.mismatches.push((k, i, got, want));
            }
            match want {
                Some(_) => tally.hits += 1,
                None => tally.misses += 1,
            }
            let direct = world.trimesh().cast_local_ray(&Ray::new(o, d), max, false);
            tally.retried += usize::from(want.is_some() && direct.is_none());
        }
    }
}

/// A 60 Hz flight at 4 m/s along the axis with sway and small attitude changes; every 150
/// frames a teleport to a random pose (random arc length, offset up to 0.8 R, attitude up
/// to ±0.5 rad) from which the flight goes on.
fn flight(tunnel: &Tunnel, frames: usize) -> Vec<Isometry3<f64>> {
    let axis = &tunnel.axis;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut s0, mut t0, mut jump) = (3.0, 0.0, Isometry3::identity());
    (0..frames)
        .map(|k| {
            let t = k as f64 / 60.0;
            if k % 150 == 149 {
                s0 = rng.random_range(3.0..axis.length_m() - 20.0);
                t0 = t;
                jump = Isometry3::from_parts(
                    Translation3::new(
                        0.0,
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                    ),
                    UnitQuaternion::from_euler_angles(
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                    ),
                );
            }
            let s = (s0 + 4.0 * (t - t0)).min(axis.length_m() - 1.0);
            let base = axis.pose_at(s);
            let sway = Isometry3::from_parts(
                Translation3::new(0.0, 0.3 * (0.4 * t).sin(), 0.15 * (0.7 * t).sin()),
                UnitQuaternion::from_euler_angles(
                    0.05 * (1.3 * t).sin(),
                    0.08 + 0.04 * (0.9 * t).sin(),
                    0.1 * (0.5 * t).sin(),
                ),
            );
            base * jump * sway
        })
        .collect()
}

#[test]
fn fan_matches_reference_cast_over_a_long_rough_flight_with_teleports() {
    let tunnel = rough_tunnel(true);
    assert!(tunnel.mesh.triangles.len() > 40_000);
    let world = World::from_tunnel(&tunnel).unwrap();
    let mut tally = Tally::default();
    for (k, pose) in flight(&tunnel, 1200).iter().enumerate() {
        compare(&world, pose, k, &mut tally);
    }
    assert!(
        tally.mismatches.is_empty(),
        "{} of {} beams differ, first: {:?}",
        tally.mismatches.len(),
        tally.hits + tally.misses,
        &tally.mismatches[..tally.mismatches.len().min(5)]
    );
    assert_eq!(tally.hits + tally.misses, 1200 * 720);
    // Mostly hits; teleports that land outside the rough wall give misses (and retries).
    assert!(tally.hits > 1200 * 600 && tally.misses > 0, "{tally:?}");
}

#[test]
fn fan_matches_reference_on_rings_near_and_outside_the_wall_and_out_of_open_ends() {
    let tunnel = rough_tunnel(false);
    let world = World::from_tunnel(&tunnel).unwrap();
    let axis = &tunnel.axis;
    let r = 2.5;
    let mut poses = Vec::new();
    // Exactly on vertex rings (ring step 0.25 m): beams in a ring's plane graze edges.
    for k in 0..40 {
        poses.push(axis.pose_at(10.0 + 0.25 * k as f64));
    }
    // Close to and beyond the (rough) wall, in every direction around the axis.
    for k in 0..24 {
        let a = k as f64 * std::f64::consts::TAU / 24.0;
        for f in [0.9, 1.0, 1.2, 1.6] {
            let off = Translation3::new(0.0, f * r * a.cos(), f * r * a.sin());
            poses.push(axis.pose_at(30.0 + k as f64) * off);
        }
    }
    // Far outside the tunnel, and looking out of both open ends.
    poses.push(Isometry3::translation(0.0, 0.0, 40.0));
    poses.push(Isometry3::translation(-10.0, 3.0, 0.0));
    poses.push(axis.pose_at(0.5));
    poses.push(axis.pose_at(axis.length_m() - 0.5));
    poses.push(axis.pose_at(1.0) * UnitQuaternion::from_euler_angles(0.0, 0.0, 3.0));
    let mut tally = Tally::default();
    for (k, pose) in poses.iter().enumerate() {
        compare(&world, pose, k, &mut tally);
    }
    assert!(tally.mismatches.is_empty(), "{:?}", &tally.mismatches);
    assert!(tally.misses > 1000 && tally.hits > 50_000, "{tally:?}");
}

#[test]
fn fan_retries_edge_slips_like_the_reference() {
    // A smooth straight tunnel with capped ends, rings every 0.25 m along +x: rays from
    // points of a ring's plane (here the end cap's) meet the wall exactly on the ring's edges
    // and some slip through.
    let mut spec = TunnelSpec::new(Shape::Straight);
    spec.length_m = 20.0;
    let world = World::from_tunnel(&generate(&spec).unwrap()).unwrap();
    let mut tally = Tally::default();
    let origins = [
        (0.0, 0.0),
        (0.0, 0.1),
        (0.0, -0.1),
        (0.25, 0.1),
        (10.0, 0.0),
    ];
    for (k, (x, z)) in origins.into_iter().enumerate() {
        let o = parry3d::math::Vector::new(x, 0.0, z);
        let fan = world.ray_fan(o);
        for i in 0..1440 {
            let a = (i / 2) as f32 * std::f32::consts::TAU / 720.0;
            let (s, c) = a.sin_cos();
            let d = if i % 2 == 0 {
                parry3d::math::Vector::new(0.0, c, s)
            } else {
                parry3d::math::Vector::new(c * 0.70710677, s, c * 0.70710677)
            };
            let (got, want) = (fan.cast(d, 30.0), world.cast_ray_f32(o, d, 30.0));
            if got.map(f32::to_bits) != want.map(f32::to_bits) {
                tally.mismatches.push((k, i, got, want));
            }
            let direct = world.trimesh().cast_local_ray(&Ray::new(o, d), 30.0, false);
            tally.retried += usize::from(want.is_some() && direct.is_none());
            tally.hits += usize::from(want.is_some());
        }
    }
    assert!(tally.mismatches.is_empty(), "{:?}", &tally.mismatches);
    assert!(tally.retried > 0 && tally.hits > 6000, "{tally:?}");
}

#[test]
fn lidar_scan_equals_per_beam_reference_cast() {
    let tunnel = rough_tunnel(true);
    let world = World::from_tunnel(&tunnel).unwrap();
    let mut top = LidarModel::hokuyo_ust10lx_top();
    let mut bottom = LidarModel::default_bottom();
    for c in [&mut top, &mut bottom] {
        c.range_noise_sigma_m = 0.0;
        c.geometry.range_min_m = 0.5;
    }
    let lidars = LidarPair::new(top, bottom).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut nan = 0;
    for (k, pose) in flight(&tunnel, 300).iter().enumerate().step_by(7) {
        lidars.cast(&world, pose, 0, k as u64, &mut rng, &mut scan);
        for (c, ranges) in [(top, scan.top.ranges()), (bottom, scan.bottom.ranges())] {
            let o = to_parry(&(pose * Point3::from(c.geometry.mount_offset_m)).coords);
            assert_eq!(ranges.len(), c.geometry.beams());
            for (i, &got) in ranges.iter().enumerate() {
                let d = to_parry(&(pose.rotation * Vector3::from(c.geometry.beam_direction(i))));
                let want = world
                    .cast_ray_f32(o, d, c.geometry.range_max_m as f32)
                    .filter(|&r| r >= c.geometry.range_min_m as f32)
                    .unwrap_or(f32::NAN);
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "pose {k} beam {i}: {got} vs {want}"
                );
                nan += usize::from(got.is_nan());
            }
        }
    }
    // Some beams fall below the raised range_min (close wall after a teleport) or miss.
    assert!(nan > 0);
}

#[test]
fn fan_matches_reference_on_tiny_meshes() {
    // One triangle (a BVH whose root is a single leaf) and a horseshoe tunnel piece.
    let one = Mesh {
        vertices: vec![[1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [1.0, 0.0, 1.0]],
        triangles: vec![[0, 1, 2]],
    };
    let mut spec = TunnelSpec::new(Shape::Straight);
    spec.length_m = 3.0;
    spec.section = SectionShape::Horseshoe { floor_depth_m: 1.2 };
    let small = generate(&spec).unwrap().mesh;
    for mesh in [one, small] {
        let world = World::new(&mesh, None).unwrap();
        let mut tally = Tally::default();
        for k in 0..20 {
            let pose = Isometry3::from_parts(
                Translation3::new(0.1 * k as f64, 0.05 * k as f64 - 0.5, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.1 * k as f64, 0.3 * k as f64),
            );
            compare(&world, &pose, k, &mut tally);
        }
        assert!(tally.mismatches.is_empty(), "{:?}", &tally.mismatches);
        assert!(tally.hits > 0 && tally.misses > 0, "{tally:?}");
    }
}
