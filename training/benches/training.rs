//! One training step (forward + backward + RMSProp, batch 64, MSE) on random
//! sparse images (~720 lit pixels of 4800): our model of fused candle ops
//! (`YawCnn`: sparse conv1, im2col gather + matmul with their pooling) against
//! candle's built-in conv2d model over the same variables.
//! Samples/s = 64 / median step time.
//!
//! `cargo bench -p tunnel-training --bench training`

use std::time::Duration;

use candle_core::{Device, Tensor};
use candle_nn::Optimizer;
use criterion::{Criterion, criterion_group, criterion_main};
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::random_sparse_image;
use tunnel_training::init::init_varmap;
use tunnel_training::net::{ReferenceCnn, YawCnn, batch_chwn, batch_nchw};
use tunnel_training::rmsprop::{RmsProp, RmsPropConfig};
use tunnel_training::train::train_step;

const BATCH: usize = 64;

fn bench(c: &mut Criterion) {
    // As `train` does (both models benefit).
    tunnel_training::train::tune_allocator_for_training();
    let norm = Normalisation::default();
    let imgs: Vec<Vec<f32>> = (0..BATCH as u64)
        .map(|s| random_sparse_image(s, 720))
        .collect();
    let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
    let labels: Vec<f32> = (0..BATCH)
        .map(|i| (i as f32 / BATCH as f32) - 0.5)
        .collect();
    let labels = Tensor::from_vec(labels, BATCH, &Device::Cpu).expect("labels");

    let mut g = c.benchmark_group("train_step_batch64");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(12));

    let vm = init_varmap(1).expect("init");
    let gather = YawCnn::new(&vm).expect("model");
    let mut opt = RmsProp::new(vm.all_vars(), RmsPropConfig::default()).expect("opt");
    g.bench_function("gather_im2col", |b| {
        b.iter(|| {
            train_step(
                || gather.forward(&batch_chwn(&refs, &norm)?),
                &labels,
                &mut opt,
            )
            .expect("step")
        })
    });

    let vm = init_varmap(1).expect("init");
    let reference = ReferenceCnn::new(&vm).expect("model");
    let mut opt = RmsProp::new(vm.all_vars(), RmsPropConfig::default()).expect("opt");
    g.bench_function("builtin_conv2d", |b| {
        b.iter(|| {
            train_step(
                || reference.forward(&batch_nchw(&refs, &norm)?),
                &labels,
                &mut opt,
            )
            .expect("step")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
