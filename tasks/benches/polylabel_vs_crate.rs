//! Our bounded polylabel against the `polylabel` crate on the same polygons
//! (simplified sections of analytic tunnels, and one raw 360-vertex section)
//! at the same precision (1 cm). The crate works in f64 on `geo` types; the
//! conversion to those types is done outside the timed loop. A last case
//! times our worst case (probe cap reached on a 360-vertex thin polygon).
//!
//! `cargo bench -p tunnel-tasks --bench polylabel_vs_crate -- --warm-up-time 1 --measurement-time 3`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use geo::{Coord, LineString, Polygon};
use std::hint::black_box;
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::polylabel::{DEFAULT_PRECISION_M, Polylabel};
use tunnel_tasks::rdp::{DEFAULT_EPSILON_M, Rdp};
use tunnel_tasks::section::{SectionConfig, SectionExtractor, SectionPolygon};
use tunnel_tasks::synthetic::SyntheticTunnel;

/// (name, section polygon) pairs: simplified unless the name says raw.
fn polygons() -> Vec<(&'static str, SectionPolygon)> {
    let cases = [
        (
            "circle2",
            SyntheticTunnel::circle(2.0).with_offset(0.3, -0.2),
            true,
        ),
        (
            "circle5_offaxis",
            SyntheticTunnel::circle(5.0).with_offset(1.5, -1.0),
            true,
        ),
        (
            "horseshoe2",
            SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.3, 0.2),
            true,
        ),
        (
            "horseshoe4_yawed",
            SyntheticTunnel::horseshoe(4.0, 2.5).with_attitude(0.2, 0.05, -0.05),
            true,
        ),
        (
            "horseshoe2_raw360",
            SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.3, 0.2),
            false,
        ),
    ];
    let mut out = Vec::new();
    for (name, tunnel, simplify) in cases {
        let scan = tunnel.with_noise(0.01, 5).scan();
        let mut cloud = PointCloud::new();
        Fusion::new(&scan)
            .step(
                &scan,
                tunnel.roll_rad as f32,
                tunnel.pitch_rad as f32,
                &mut cloud,
            )
            .expect("fusion");
        let mut poly = SectionPolygon::new();
        SectionExtractor::new(SectionConfig::default())
            .step(cloud.points(), tunnel.yaw_rad as f32, &mut poly)
            .expect("section");
        if simplify {
            let mut simple = SectionPolygon::new();
            Rdp::new()
                .step(&poly, DEFAULT_EPSILON_M, &mut simple)
                .expect("rdp");
            poly = simple;
        }
        out.push((name, poly));
    }
    out
}

fn to_geo(poly: &[[f32; 2]]) -> Polygon<f64> {
    let ring: Vec<Coord<f64>> = poly
        .iter()
        .map(|v| Coord {
            x: v[0] as f64,
            y: v[1] as f64,
        })
        .collect();
    Polygon::new(LineString::new(ring), vec![])
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("polylabel_vs_crate");
    let mut ours = Polylabel::new();
    for (name, poly) in polygons() {
        let geo_poly = to_geo(&poly);
        // Same answer (within precision) before timing anything.
        let mine = ours.step(&poly, DEFAULT_PRECISION_M).expect("ours");
        let theirs = polylabel::polylabel(&geo_poly, &(DEFAULT_PRECISION_M as f64)).expect("crate");
        let d =
            tunnel_tasks::polylabel::signed_distance([theirs.x() as f32, theirs.y() as f32], &poly);
        assert!(
            (mine.radius_m - d).abs() <= 2.0 * DEFAULT_PRECISION_M,
            "{name}: {} vs {d}",
            mine.radius_m
        );
        println!(
            "{name}: {} vertices, ours rc {:.4} ({} cells), crate rc {d:.4}",
            poly.len(),
            mine.radius_m,
            mine.probed_cells
        );

        group.bench_with_input(BenchmarkId::new("ours", name), &poly, |b, p| {
            b.iter(|| black_box(ours.step(black_box(p), DEFAULT_PRECISION_M).ok()))
        });
        group.bench_with_input(BenchmarkId::new("crate", name), &geo_poly, |b, p| {
            b.iter(|| {
                black_box(polylabel::polylabel(black_box(p), &(DEFAULT_PRECISION_M as f64)).ok())
            })
        });
    }
    // Worst case of ours (the crate has no bound): a 360-vertex ellipse,
    // 10 m × 1 cm, at a precision it cannot reach before the probe cap.
    let thin: SectionPolygon = (0..360)
        .map(|i| {
            let a = i as f32 * core::f32::consts::TAU / 360.0;
            [5.0 * a.cos(), 0.005 * a.sin()]
        })
        .collect();
    let capped = ours.step(&thin, 1e-5).expect("thin");
    assert!(!capped.converged);
    println!(
        "thin360_capped: {} cells (cap), rc {:.5}",
        capped.probed_cells, capped.radius_m
    );
    group.bench_with_input(BenchmarkId::new("ours", "thin360_capped"), &thin, |b, p| {
        b.iter(|| black_box(ours.step(black_box(p), 1e-5).ok()))
    });
    group.finish();
}

criterion_group!(vs_crate, benches);
criterion_main!(vs_crate);
