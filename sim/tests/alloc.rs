//! The per-frame LiDAR cast (a [`tunnel_sim::world::RayFan`] per LiDAR) allocates nothing
//! (counting global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::SeedableRng;
use tunnel_sim::lidar::{LidarConfig, LidarPair, empty_scan_sample};
use tunnel_sim::tunnel::{Shape, TunnelSpec, generate};
use tunnel_sim::world::World;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn lidar_cast_and_clearance_do_not_allocate() {
    let mut spec = TunnelSpec::new(Shape::S);
    spec.length_m = 60.0;
    spec.roughness = 0.2;
    let tunnel = generate(&spec).unwrap();
    let world = World::from_tunnel(&tunnel).unwrap();
    let mut top = LidarConfig::default_top();
    top.dropout_probability = 0.1;
    let lidars = LidarPair::new(top, LidarConfig::default_bottom()).unwrap();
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
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut sum = 0.0;
    for (k, pose) in poses.iter().enumerate() {
        lidars.cast(&world, pose, k as u64, k as u64, &mut rng, &mut scan);
        sum += world.clearance(&pose.translation.vector.into());
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert_eq!(
        after - before,
        0,
        "allocations during {} scans",
        poses.len()
    );
    assert!(sum > 0.0 && scan.top.ranges().iter().any(|r| r.is_finite()));
}
