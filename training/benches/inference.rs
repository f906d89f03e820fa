//! One-image inference: `YawNet` (ours) vs candle's forward on the same
//! weights (built-in conv2d reference and the gather training model).
//!
//! `YawNet` computes only the output pixels the lit input pixels reach, so
//! its time depends on the image: it is measured on real rasters of analytic
//! scans in a 1 m (the `eight`), 2 m (`double-s`) and 5 m (the largest
//! trained) tunnel, on a random image with 720 scattered lit pixels (nearly
//! every pixel reached), and densely (`infer_dense`, every pixel computed:
//! the worst case whatever the image).
//!
//! `cargo bench -p tunnel-training --bench inference`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{
    analytic_raster, random_sparse_image, save_seeded_weights, temp_dir,
};
use tunnel_models::weights::load_weights;
use tunnel_tasks::raster::{IMAGE_LEN, Image};
use tunnel_tasks::synthetic::SyntheticTunnel;
use tunnel_training::net::{ReferenceCnn, YawCnn, batch_chwn, batch_nchw};

fn bench(c: &mut Criterion) {
    let dir = temp_dir("bench-inference");
    let norm = Normalisation::default();
    let path = save_seeded_weights(&dir, 1, norm);
    let loaded = load_weights(&path).expect("load");
    let vm = tunnel_training::save::to_varmap(&loaded).expect("varmap");
    let reference = ReferenceCnn::new(&vm).expect("reference");
    let gather = YawCnn::new(&vm).expect("gather");
    let mut net = YawNet::new(&loaded).expect("yawnet");
    let raw = random_sparse_image(42, 720);
    let mut img: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    img.copy_from_slice(&raw);

    let mut g = c.benchmark_group("yaw_inference");
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("yawnet_ours_scattered_720", |b| {
        b.iter(|| net.infer(black_box(&img)))
    });
    g.bench_function("yawnet_ours_dense_worst_case", |b| {
        b.iter(|| net.infer_dense(black_box(&img)))
    });
    for (name, tunnel) in [
        ("yawnet_ours_tunnel_r1m", SyntheticTunnel::circle(1.0)),
        (
            "yawnet_ours_tunnel_r2m",
            SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.5, -0.3),
        ),
        ("yawnet_ours_tunnel_r5m", SyntheticTunnel::circle(5.0)),
    ] {
        let mut t: Box<Image> = Box::new([0.0; IMAGE_LEN]);
        t.copy_from_slice(&analytic_raster(&tunnel));
        g.bench_function(name, |b| b.iter(|| net.infer(black_box(&t))));
    }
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
