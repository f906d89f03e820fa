//! The shipped CNN on every code path this CPU has, side by side in one run:
//! the portable path (what a board without a fast path runs) against AVX2 +
//! FMA on x86_64 (NEON on aarch64). Rounds alternate the paths; each round
//! times a batch of inferences per path and image, and the table gives the
//! median over rounds of the time per inference and the ratio to the fastest.
//!
//! Images: rasters of analytic scans in a 1 m (the `eight`), 2 m
//! (`double-s`) and 5 m tunnel, 720 scattered lit pixels, and the dense pass
//! (`infer_dense`, the worst case whatever the image).
//!
//! `cargo bench -p tunnel-models --bench code_paths`

use std::hint::black_box;
use std::time::Instant;

use tunnel_models::testutil::{SHIPPED_WEIGHTS, analytic_raster, random_sparse_image, to_image};
use tunnel_models::{CodePath, YawNet};
use tunnel_tasks::raster::Image;
use tunnel_tasks::synthetic::SyntheticTunnel;

const ROUNDS: usize = 31;
const BATCH: u32 = 100;

fn main() {
    let sparse = to_image(&random_sparse_image(42, 720));
    let cases: Vec<(&str, Box<Image>, bool)> = vec![
        (
            "tunnel r = 1 m",
            to_image(&analytic_raster(&SyntheticTunnel::circle(1.0))),
            false,
        ),
        (
            "tunnel r = 2 m",
            to_image(&analytic_raster(
                &SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.5, -0.3),
            )),
            false,
        ),
        (
            "tunnel r = 5 m",
            to_image(&analytic_raster(&SyntheticTunnel::circle(5.0))),
            false,
        ),
        ("720 scattered pixels", sparse.clone(), false),
        ("dense (worst case)", sparse, true),
    ];
    let mut nets: Vec<(CodePath, YawNet)> = CodePath::ALL
        .into_iter()
        .filter(|p| p.available())
        .map(|p| {
            let mut net = YawNet::load(SHIPPED_WEIGHTS).expect("shipped weights");
            net.set_code_path(p).expect("available path");
            (p, net)
        })
        .collect();
    // samples[case][path]: µs per inference, one per round.
    let mut samples = vec![vec![Vec::with_capacity(ROUNDS); nets.len()]; cases.len()];
    for _ in 0..ROUNDS {
        for (c, (_, img, dense)) in cases.iter().enumerate() {
            for (n, (_, net)) in nets.iter_mut().enumerate() {
                let t = Instant::now();
                for _ in 0..BATCH {
                    black_box(if *dense {
                        net.infer_dense(black_box(img))
                    } else {
                        net.infer(black_box(img))
                    });
                }
                samples[c][n].push(t.elapsed().as_secs_f64() * 1e6 / f64::from(BATCH));
            }
        }
    }
    let names: Vec<&str> = nets.iter().map(|(p, _)| p.name()).collect();
    println!("median µs per inference over {ROUNDS} rounds of {BATCH} (ratio to the fastest)");
    println!("| image | {} |", names.join(" | "));
    println!("|---|{}", "---|".repeat(names.len()));
    for ((name, _, _), per_path) in cases.iter().zip(&mut samples) {
        let medians: Vec<f64> = per_path.iter_mut().map(|s| median(s)).collect();
        let best = medians.iter().copied().fold(f64::INFINITY, f64::min);
        let cells: Vec<String> = medians
            .iter()
            .map(|m| format!("{m:.1} ({:.2}×)", m / best))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
}

/// The median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
