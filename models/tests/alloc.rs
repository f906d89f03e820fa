//! Proves `YawNet::infer` and `GeometricYaw::estimate` make no heap
//! allocation (a counting global allocator; its own test binary).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCS_ALL: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations made by this thread (the test harness's other threads
    /// allocate at any time, so a process-wide count would be noisy).
    static THREAD_ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    ALLOCS_ALL.fetch_add(1, Ordering::Relaxed);
    let _ = THREAD_ALLOCS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations made so far by the calling thread.
fn allocs() -> usize {
    THREAD_ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{random_sparse_image, save_seeded_weights, temp_dir};
use tunnel_tasks::raster::{IMAGE_LEN, Image};

#[test]
fn inference_makes_no_allocation() {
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
    let mut sum = 0.0;
    let before = allocs();
    for img in &images {
        sum += net.infer(img);
    }
    let after = allocs();
    assert!(sum.is_finite());
    assert_eq!(
        after - before,
        0,
        "{} allocations in 20 inferences",
        after - before
    );
    // The counter works: an allocation is seen.
    let v = std::hint::black_box(vec![1u8; 10]);
    assert!(allocs() > after && ALLOCS_ALL.load(Ordering::Relaxed) > 0);
    drop(v);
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
    let before = allocs();
    let mut psi = 0.0;
    for _ in 0..5 {
        psi += est
            .estimate(cloud.top(), cloud.bottom())
            .map(|e| e.psi_d_rad)
            .unwrap_or(f32::NAN);
        let _ = est.estimate(&[], &[]);
    }
    let after = allocs();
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
        let before = allocs();
        let y = net.infer(&img);
        let after = allocs();
        (y, after - before)
    });
    let (y, allocs) = handle.join().unwrap();
    assert!(y.is_finite());
    assert_eq!(
        allocs, 0,
        "inference on a warmed-up thread allocated {allocs} times"
    );
}
