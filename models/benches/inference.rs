//! One-image inference: `YawNet` (ours) vs candle's forward on the same
//! weights (built-in conv2d reference and the gather training model).
//!
//! `cargo bench -p tunnel-models --bench inference`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::net::{ReferenceCnn, YawCnn, batch_chwn, batch_nchw};
use tunnel_models::testutil::{random_sparse_image, save_seeded_weights, temp_dir};
use tunnel_models::weights::load_weights;
use tunnel_tasks::raster::{IMAGE_LEN, Image};

fn bench(c: &mut Criterion) {
    let dir = temp_dir("bench-inference");
    let norm = Normalisation::default();
    let path = save_seeded_weights(&dir, 1, norm);
    let loaded = load_weights(&path).expect("load");
    let vm = loaded.to_varmap().expect("varmap");
    let reference = ReferenceCnn::new(&vm).expect("reference");
    let gather = YawCnn::new(&vm).expect("gather");
    let mut net = YawNet::new(&loaded).expect("yawnet");
    let raw = random_sparse_image(42, 720);
    let mut img: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    img.copy_from_slice(&raw);

    let mut g = c.benchmark_group("yaw_inference");
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("yawnet_ours", |b| b.iter(|| net.infer(black_box(&img))));
    g.bench_function("candle_conv2d", |b| {
        b.iter(|| {
            let x = batch_nchw(&[black_box(&raw[..])], &norm).expect("batch");
            reference.forward(&x).expect("forward")
        })
    });
    g.bench_function("candle_gather", |b| {
        b.iter(|| {
            let x = batch_chwn(&[black_box(&raw[..])], &norm).expect("batch");
            gather.forward(&x).expect("forward")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
