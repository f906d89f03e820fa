//! The weighted circle fit of the geometric estimator at one candidate yaw,
//! two ways, on the same points: the 3×3 normal equations by nalgebra's
//! Cholesky (what [`Circle::fit`] does) and a dense weighted least-squares
//! solve of the n×3 system by faer's Householder QR, its workspace
//! preallocated once (`MemBuffer`/`MemStack`). Before timing, each solution
//! is compared with the section's true circle and with the other.
//!
//! `cargo bench -p tunnel-models --features faer-bench --bench circle_solve`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::qr::no_pivoting::{factor, solve};
use faer::{Mat, Par};
use tunnel_models::geometric::circle::{Circle, project, weighted_mean};
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// Tunnel radius, lateral and vertical offset of the UAV, ψd (rad).
const RADIUS_M: f64 = 2.0;
const OFFSET_M: (f64, f64) = (0.5, -0.2);
const PSI_RAD: f64 = 0.3;

/// QR block size (faer's recommendation for three columns is 1–3).
const BLOCK: usize = 3;

/// The n×3 weighted system, its QR coefficients and workspace.
struct FaerSolve {
    a: Mat<f64>,
    b: Mat<f64>,
    h: Mat<f64>,
    mem: MemBuffer,
}

impl FaerSolve {
    fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::qr_in_place_scratch::<f64>(n, 3, BLOCK, Par::Seq, Default::default()),
            solve::solve_lstsq_in_place_scratch::<f64>(n, 3, BLOCK, 1, Par::Seq),
        ]);
        Self {
            a: Mat::zeros(n, 3),
            b: Mat::zeros(n, 1),
            h: Mat::zeros(BLOCK, 3),
            mem: MemBuffer::new(req),
        }
    }

    /// The same fit as [`Circle::fit`], solved by QR of √w·[u v 1] x = −√w·(u²+v²).
    fn fit(&mut self, pts: &[[f32; 3]], weights: &[f32], psi: f64) -> Option<Circle> {
        let sc = psi.sin_cos();
        let ((mu, mv), total) = weighted_mean(pts, weights, sc)?;
        for (i, (p, &w)) in pts.iter().zip(weights).enumerate() {
            let (u, v) = project(p, sc);
            let (u, v, s) = (u - mu, v - mv, f64::from(w).sqrt());
            self.a[(i, 0)] = s * u;
            self.a[(i, 1)] = s * v;
            self.a[(i, 2)] = s;
            self.b[(i, 0)] = -s * (u * u + v * v);
        }
        let stack = MemStack::new(&mut self.mem);
        factor::qr_in_place(
            self.a.as_mut(),
            self.h.as_mut(),
            Par::Seq,
            stack,
            Default::default(),
        );
        let stack = MemStack::new(&mut self.mem);
        solve::solve_lstsq_in_place(
            self.a.as_ref(),
            self.h.as_ref(),
            self.a.as_ref(),
            self.b.as_mut(),
            Par::Seq,
            stack,
        );
        let coefficients = [self.b[(0, 0)], self.b[(1, 0)], self.b[(2, 0)]];
        Circle::of_coefficients(psi, coefficients, (mu, mv), pts, weights, total)
    }
}

/// The stabilized points of one analytic horseshoe scan pair, repeated to
/// `n` points with 1 cm noise (each copy its own seed).
fn points(n: usize, noise_m: f64) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(n);
    for seed in 0.. {
        let t = SyntheticTunnel::circle(RADIUS_M)
            .with_offset(OFFSET_M.0, OFFSET_M.1)
            .with_attitude(PSI_RAD, 0.0, 0.0)
            .with_noise(noise_m, seed);
        let scan = t.scan();
        let mut cloud = PointCloud::new();
        Fusion::new(&scan)
            .step(&scan, 0.0, 0.0, &mut cloud)
            .expect("fusion");
        out.extend(cloud.points().iter().take(n - out.len()));
        if out.len() == n {
            break;
        }
    }
    out
}

/// |centre − truth| + |radius − truth| of a fitted circle, m.
fn error_m(c: &Circle) -> f64 {
    let truth = [-OFFSET_M.0, -OFFSET_M.1];
    (c.centre_m[0] - truth[0]).hypot(c.centre_m[1] - truth[1]) + (c.radius_m - RADIUS_M).abs()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("weighted_circle_fit");
    for n in [100usize, 300, 700] {
        let pts = points(n, 0.01);
        // Tukey-like weights: every tenth point down-weighted.
        let weights: Vec<f32> = (0..n)
            .map(|i| if i % 10 == 0 { 0.3 } else { 1.0 })
            .collect();
        let mut qr = FaerSolve::new(n);
        let normal = Circle::fit(&pts, &weights, PSI_RAD).expect("normal equations");
        let faer = qr.fit(&pts, &weights, PSI_RAD).expect("faer QR");
        let exact = points(n, 0.0);
        let normal_exact = Circle::fit(&exact, &weights, PSI_RAD).expect("normal equations");
        let faer_exact = qr.fit(&exact, &weights, PSI_RAD).expect("faer QR");
        eprintln!(
            "n={n}: noise-free error vs truth: normal {:.2e} m, QR {:.2e} m; \
             1 cm noise: normal {:.2e} m, QR {:.2e} m; normal − QR {:.2e} m",
            error_m(&normal_exact),
            error_m(&faer_exact),
            error_m(&normal),
            error_m(&faer),
            (normal.radius_m - faer.radius_m).abs()
                + (normal.centre_m[0] - faer.centre_m[0])
                    .hypot(normal.centre_m[1] - faer.centre_m[1]),
        );
        group.bench_with_input(
            BenchmarkId::new("nalgebra_normal_equations", n),
            &n,
            |b, _| b.iter(|| Circle::fit(black_box(&pts), black_box(&weights), PSI_RAD)),
        );
        group.bench_with_input(BenchmarkId::new("faer_qr_preallocated", n), &n, |b, _| {
            b.iter(|| qr.fit(black_box(&pts), black_box(&weights), PSI_RAD))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
