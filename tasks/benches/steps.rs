//! Criterion benches of every per-frame step and of the whole chain, on an
//! analytic horseshoe section (360 beams per LiDAR, 1 cm noise, off-axis,
//! tilted and yawed).
//!
//! `cargo bench -p tunnel-tasks --bench steps -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tunnel_ipc::ImuSample;
use tunnel_tasks::PointCloud;
use tunnel_tasks::attitude::{AttitudeConfig, AttitudeFilter};
use tunnel_tasks::chain::{Chain, ChainConfig};
use tunnel_tasks::control::{ControlConfig, Controller};
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::polylabel::{DEFAULT_PRECISION_M, Polylabel};
use tunnel_tasks::raster::{IMAGE_LEN, raster};
use tunnel_tasks::rdp::{DEFAULT_EPSILON_M, Rdp};
use tunnel_tasks::section::{SectionConfig, SectionExtractor, SectionPolygon};
use tunnel_tasks::synthetic::SyntheticTunnel;

const ROLL: f32 = 0.05;
const PITCH: f32 = -0.05;
const PSI_D: f32 = 0.1;

fn benches(c: &mut Criterion) {
    let scan = SyntheticTunnel::horseshoe(2.0, 1.2)
        .with_offset(0.3, 0.2)
        .with_attitude(PSI_D as f64, ROLL as f64, PITCH as f64)
        .with_noise(0.01, 42)
        .scan();

    let mut attitude = AttitudeFilter::new(AttitudeConfig::default());
    let mut imu = ImuSample {
        seq: 0,
        stamp_ns: 0,
        gyro_radps: [0.01, -0.02, 0.03],
        accel_mps2: [0.1, 0.2, 9.8],
        inclinometer_rad: [0.0; 2],
        inclinometer_valid: 0,
        _pad: [0; 7],
    };
    c.bench_function("attitude", |b| {
        b.iter(|| {
            imu.stamp_ns += 1_000_000;
            black_box(attitude.update(black_box(&imu)))
        })
    });

    // Inputs of every step, computed once so each bench can run alone.
    let mut fusion = Fusion::new(&scan);
    let mut cloud = PointCloud::new();
    fusion.step(&scan, ROLL, PITCH, &mut cloud).expect("fusion");
    let mut section = SectionExtractor::new(SectionConfig::default());
    let mut poly = SectionPolygon::new();
    section
        .step(cloud.points(), PSI_D, &mut poly)
        .expect("section");
    let mut rdp = Rdp::new();
    let mut simple = SectionPolygon::new();
    rdp.step(&poly, DEFAULT_EPSILON_M, &mut simple)
        .expect("rdp");
    let mut polylabel = Polylabel::new();
    let circle = polylabel
        .step(&simple, DEFAULT_PRECISION_M)
        .expect("circle");

    c.bench_function("fusion", |b| {
        b.iter(|| black_box(fusion.step(black_box(&scan), ROLL, PITCH, &mut cloud).ok()))
    });

    let mut image = Box::new([0.0f32; IMAGE_LEN]);
    c.bench_function("raster", |b| {
        b.iter(|| black_box(raster(black_box(cloud.points()), ROLL, PITCH, &mut image)))
    });

    let mut out = SectionPolygon::new();
    c.bench_function("section", |b| {
        b.iter(|| {
            black_box(
                section
                    .step(black_box(cloud.points()), PSI_D, &mut out)
                    .ok(),
            )
        })
    });

    c.bench_function("rdp", |b| {
        b.iter(|| black_box(rdp.step(black_box(&poly), DEFAULT_EPSILON_M, &mut out).ok()))
    });

    c.bench_function("polylabel", |b| {
        b.iter(|| black_box(polylabel.step(black_box(&simple), DEFAULT_PRECISION_M).ok()))
    });

    let mut controller = Controller::new(ControlConfig::default()).expect("config");
    c.bench_function("control", |b| {
        b.iter(|| black_box(controller.step(PSI_D, black_box(&circle), 1.0 / 60.0).ok()))
    });

    let mut chain = Box::new(Chain::new(&scan, ChainConfig::default()).expect("chain"));
    c.bench_function("chain", |b| {
        b.iter(|| {
            black_box(
                chain
                    .step(black_box(&scan), ROLL, PITCH, PSI_D, 1.0 / 60.0)
                    .ok(),
            )
        })
    });
}

criterion_group!(steps, benches);
criterion_main!(steps);
