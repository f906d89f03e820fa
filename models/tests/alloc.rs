//! Proves `YawNet::infer` and `GeometricYaw::estimate` make no heap
//! allocation (the counting global allocator of `tunnel-test-support`, per
//! thread; its own test binary).

use tunnel_test_support::{CountingAllocator, assert_counting, thread_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{random_sparse_image, save_seeded_weights, temp_dir};
use tunnel_models::{CodePath, YawNet};
use tunnel_tasks::raster::{IMAGE_LEN, Image};

#[test]
fn inference_makes_no_allocation_on_any_path() {
    assert_counting();
    let dir = temp_dir("alloc");
    let path = save_seeded_weights(&dir, 5, Normalisation::default());
    let mut net = YawNet::load(&path).unwrap();
    let images: Vec<Box<Image>> = (0..20u64)
        .map(|s| {
            let mut b: Box<Image> = Box::new([0.0; IMAGE_LEN]);
            b.copy_from_slice(&random_sparse_image(s, 720));
            b
        })
        .collect();
    let paths: Vec<CodePath> = CodePath::ALL
        .into_iter()
        .filter(|p| p.available())
        .collect();
    // The portable path and this architecture's fused one.
    assert_eq!(paths.len(), 2, "{paths:?}");
    for code_path in paths {
        net.set_code_path(code_path).unwrap();
        let mut sum = 0.0;
        let before = thread_allocations();
        for img in &images {
            sum += net.infer(img) + net.infer_dense(img);
        }
        let after = thread_allocations();
        assert!(sum.is_finite());
        assert_eq!(
            after - before,
            0,
            "{} allocations in 40 inferences on {code_path:?}",
            after - before
        );
    }
}

#[test]
fn geometric_estimate_makes_no_allocation() {
    use tunnel_models::geometric::{GeometricConfig, GeometricYaw};
    use tunnel_tasks::PointCloud;
    use tunnel_tasks::fusion::Fusion;
    use tunnel_tasks::synthetic::SyntheticTunnel;
    let t = SyntheticTunnel::horseshoe(2.0, 1.2)
        .with_offset(0.4, 0.1)
        .with_attitude(0.3, -0.1, 0.2);
    let scan = t.scan();
    let mut cloud = PointCloud::new();
    Fusion::new(&scan)
        .step(&scan, -0.1, 0.2, &mut cloud)
        .unwrap();
    let mut est = GeometricYaw::new(GeometricConfig::default());
    let before = thread_allocations();
    let mut psi = 0.0;
    for _ in 0..5 {
        psi += est
            .estimate(cloud.top(), cloud.bottom())
            .map(|e| e.psi_d_rad)
            .unwrap_or(f32::NAN);
        let _ = est.estimate(&[], &[]);
    }
    let after = thread_allocations();
    assert!((psi / 5.0 - 0.3).abs() < 0.01);
    assert_eq!(after - before, 0);
}

#[test]
fn inference_on_another_thread_makes_no_allocation() {
    // Built on one thread, run on another (as the executive's frame thread
    // would): no thread-local state may allocate on a thread's first use.
    let dir = temp_dir("alloc-thread");
    let path = save_seeded_weights(&dir, 6, Normalisation::default());
    let mut net = YawNet::load(&path).unwrap();
    let mut img: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    img.copy_from_slice(&random_sparse_image(3, 720));
    let handle = std::thread::spawn(move || {
        let before = thread_allocations();
        let y = net.infer(&img);
        let after = thread_allocations();
        (y, after - before)
    });
    let (y, allocs) = handle.join().unwrap();
    assert!(y.is_finite());
    assert_eq!(
        allocs, 0,
        "inference on a warmed-up thread allocated {allocs} times"
    );
}
