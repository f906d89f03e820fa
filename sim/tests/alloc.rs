//! The per-frame LiDAR cast (a [`tunnel_sim::world::RayFan`] per LiDAR) allocates nothing
//! (counting global allocator).

use rand::SeedableRng;
use tunnel_sim::lidar::{LidarModel, LidarPair, empty_scan_sample};
use tunnel_sim::tunnel::{Shape, TunnelSpec, generate};
use tunnel_sim::world::World;

use tunnel_test_support::{CountingAllocator, assert_counting, count_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn lidar_cast_and_clearance_do_not_allocate() {
    assert_counting();
    let mut spec = TunnelSpec::new(Shape::S);
    spec.length_m = 60.0;
    spec.roughness = 0.2;
    let tunnel = generate(&spec).unwrap();
    let world = World::from_tunnel(&tunnel).unwrap();
    let mut top = LidarModel::default_top();
    top.dropout_probability = 0.1;
    let lidars = LidarPair::new(top, LidarModel::default_bottom()).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // Along the axis, a 60 Hz flight at 4 m/s, a pose outside the tunnel (all beams miss
    // and are retried) and one near the wall.
    let mut poses: Vec<_> = (0..50)
        .map(|k| tunnel.axis.pose_at(5.0 + k as f64))
        .collect();
    poses.extend((0..60).map(|k| tunnel.axis.pose_at(20.0 + k as f64 * 4.0 / 60.0)));
    poses.push(nalgebra::Isometry3::translation(0.0, 0.0, 30.0));
    poses.push(tunnel.axis.pose_at(30.0) * nalgebra::Translation3::new(0.0, 1.9, 0.0));
    let mut sum = 0.0;
    let ((), seen) = count_allocations(|| {
        for (k, pose) in poses.iter().enumerate() {
            lidars.cast(&world, pose, k as u64, k as u64, &mut rng, &mut scan);
            sum += world.clearance(&pose.translation.vector.into());
        }
    });
    assert_eq!(seen.process, 0, "allocations during {} scans", poses.len());
    assert!(sum > 0.0 && scan.top.ranges().iter().any(|r| r.is_finite()));
}
