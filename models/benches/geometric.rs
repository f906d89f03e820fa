//! The geometric yaw estimator on one analytic horseshoe scan pair
//! (360 beams per LiDAR, 1 cm noise, off-axis, rolled, pitched, ψd = 25°),
//! robust (the default) and plain.
//!
//! `cargo bench -p tunnel-models --bench geometric`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tunnel_models::geometric::{GeometricConfig, GeometricYaw};
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::synthetic::SyntheticTunnel;

fn bench(c: &mut Criterion) {
    let (roll, pitch) = (0.15f32, -0.1f32);
    let t = SyntheticTunnel::horseshoe(2.0, 1.2)
        .with_offset(0.5, -0.2)
        .with_attitude(25f64.to_radians(), roll.into(), pitch.into())
        .with_noise(0.01, 7);
    let scan = t.scan();
    let mut cloud = PointCloud::new();
    Fusion::new(&scan)
        .step(&scan, roll, pitch, &mut cloud)
        .expect("fusion");
    let mut robust = GeometricYaw::new(GeometricConfig::default());
    c.bench_function("geometric_yaw/horseshoe_720_points", |b| {
        b.iter(|| robust.estimate(black_box(cloud.top()), black_box(cloud.bottom())))
    });
    // The same scan by the plain fit (no trim, no reweighting), as before
    // the estimator was made robust.
    let mut plain = GeometricYaw::new(GeometricConfig {
        robust_rounds: 0,
        trim_range_ratio: f32::INFINITY,
        ..Default::default()
    });
    c.bench_function("geometric_yaw/horseshoe_720_points_plain", |b| {
        b.iter(|| plain.estimate(black_box(cloud.top()), black_box(cloud.bottom())))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
