//! Property tests of the pure geometry: polylabel against a brute-force grid
//! on random star-shaped polygons, and RDP's ε guarantee.

use proptest::prelude::*;
use tunnel_tasks::polylabel::{DEFAULT_PRECISION_M, Polylabel, PolylabelError, signed_distance};
use tunnel_tasks::rdp::{Rdp, segment_dist2};
use tunnel_tasks::section::{SECTION_BINS, SectionPolygon};

/// A star-shaped polygon around (cy, cz): vertex i at angle
/// (i + jitter_i)·2π/n with radius r_i, counter-clockwise.
fn star(center: (f32, f32), parts: &[(f32, f32)]) -> SectionPolygon {
    let n = parts.len() as f32;
    parts
        .iter()
        .enumerate()
        .map(|(i, &(jitter, r))| {
            let a = (i as f32 + jitter) * core::f32::consts::TAU / n;
            [center.0 + r * a.cos(), center.1 + r * a.sin()]
        })
        .collect()
}

fn star_strategy(max_vertices: usize) -> impl Strategy<Value = SectionPolygon> {
    (
        (-2.0f32..2.0, -2.0f32..2.0),
        prop::collection::vec((0.0f32..0.9, 0.2f32..3.0), 3..max_vertices),
    )
        .prop_map(|(c, parts)| star(c, &parts))
}

/// Best signed distance over a `k`×`k` grid of the bounding box, and the grid step.
fn grid_optimum(poly: &[[f32; 2]], k: usize) -> (f32, f32) {
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for v in poly {
        lo = [lo[0].min(v[0]), lo[1].min(v[1])];
        hi = [hi[0].max(v[0]), hi[1].max(v[1])];
    }
    let step = (hi[0] - lo[0]).max(hi[1] - lo[1]) / (k - 1) as f32;
    let mut best = f32::NEG_INFINITY;
    for i in 0..k {
        for j in 0..k {
            let p = [lo[0] + i as f32 * step, lo[1] + j as f32 * step];
            best = best.max(signed_distance(p, poly));
        }
    }
    (best, step)
}

/// What polylabel guarantees, checked against a 160×160 grid: a circle inside
/// the polygon whose radius is its centre's distance to the boundary, never
/// larger than the optimum; and, when it converged, within the precision of
/// it. It must converge unless the polygon is a sliver whose optimum is under
/// 2 % of its size (then localising a centimetre circle along metres of
/// sliver may need more cells than the probe cap, and `converged` says so).
fn check_against_grid(
    poly: &[[f32; 2]],
    c: &tunnel_tasks::polylabel::InscribedCircle,
) -> Result<(), TestCaseError> {
    let d = signed_distance(c.center_m, poly);
    prop_assert!(d > 0.0, "centre outside: {d}");
    prop_assert!(
        (d - c.radius_m).abs() < 1e-5,
        "radius {} vs distance {d}",
        c.radius_m
    );
    let (grid, step) = grid_optimum(poly, 160);
    prop_assert!(
        c.radius_m <= grid + step * core::f32::consts::FRAC_1_SQRT_2 + 1e-4,
        "{} > grid {grid}",
        c.radius_m
    );
    let side = step * 159.0;
    prop_assert!(
        c.converged || grid < 0.02 * side,
        "not converged, optimum {grid} of {side}"
    );
    if c.converged {
        prop_assert!(
            c.radius_m >= grid - DEFAULT_PRECISION_M - 1e-4,
            "{} < grid {grid}",
            c.radius_m
        );
    }
    Ok(())
}

/// The sliver triangle proptest found (inscribed radius ≈ 9 mm, 5 m long):
/// a valid circle whether or not the probe cap stops the search.
#[test]
fn polylabel_on_a_sliver_triangle_stays_a_valid_circle() {
    let poly: SectionPolygon = [
        [0.20929953, 0.34737703],
        [-1.8632019, 2.1018186],
        [2.0462258, -1.2493033],
    ]
    .into_iter()
    .collect();
    let c = Polylabel::new().step(&poly, DEFAULT_PRECISION_M).unwrap();
    check_against_grid(&poly, &c).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn polylabel_matches_brute_force(poly in star_strategy(40)) {
        let c = Polylabel::new().step(&poly, DEFAULT_PRECISION_M).unwrap();
        check_against_grid(&poly, &c)?;
    }

    #[test]
    fn polylabel_rejects_collinear(a in -5.0f32..5.0, b in -5.0f32..5.0, dir in 0.0f32..6.0, n in 3usize..30) {
        let (s, c) = dir.sin_cos();
        let line: SectionPolygon = (0..n).map(|i| {
            let t = i as f32 * 0.37 - 3.0;
            [a + t * c, b + t * s]
        }).collect();
        let r = Polylabel::new().step(&line, DEFAULT_PRECISION_M);
        prop_assert!(matches!(r, Err(PolylabelError::Degenerate)), "{r:?}");
    }

    #[test]
    fn polylabel_thin_polygons_stay_bounded(len in 1.0f32..1000.0, width in 1e-4f32..1e-2, angle in 0.0f32..6.0) {
        let (s, c) = angle.sin_cos();
        let rect = [[0.0, 0.0], [len, 0.0], [len, width], [0.0, width]];
        let rot: SectionPolygon = rect.iter().map(|p| [p[0] * c - p[1] * s, p[0] * s + p[1] * c]).collect();
        match Polylabel::new().step(&rot, DEFAULT_PRECISION_M) {
            Ok(circle) => {
                prop_assert!(circle.radius_m > 0.0 && circle.radius_m <= 0.5 * width + 1e-4);
                prop_assert!(signed_distance(circle.center_m, &rot) > 0.0);
            }
            Err(e) => prop_assert!(matches!(e, PolylabelError::NoInteriorPoint | PolylabelError::Degenerate), "{e:?}"),
        }
    }

    #[test]
    fn rdp_drops_only_vertices_within_epsilon(poly in star_strategy(SECTION_BINS), eps in 0.0f32..0.5) {
        let mut out = SectionPolygon::new();
        let rep = Rdp::new().step(&poly, eps, &mut out).unwrap();
        prop_assert_eq!(rep.vertices_in, poly.len());
        prop_assert_eq!(rep.vertices_out, out.len());
        // Endpoints of the split (vertex 0 and the vertex farthest from it) kept.
        prop_assert_eq!(out[0], poly[0]);
        let far = poly.iter().map(|v| (v[0] - poly[0][0]).hypot(v[1] - poly[0][1])).fold(0.0f32, f32::max);
        prop_assert!(out.iter().any(|v| ((v[0] - poly[0][0]).hypot(v[1] - poly[0][1]) - far).abs() < 1e-6));
        // The output is a subsequence of the input.
        let mut it = poly.iter();
        for v in &out {
            prop_assert!(it.any(|p| p == v), "{v:?} not in order");
        }
        // Every vertex (dropped or kept) lies within ε of the simplified ring.
        let m = out.len();
        for p in &poly {
            let d2 = (0..m).map(|k| segment_dist2(*p, out[k], out[(k + 1) % m])).fold(f32::INFINITY, f32::min);
            prop_assert!(d2.sqrt() <= eps + 1e-5, "vertex {p:?} is {} from the result (eps {eps})", d2.sqrt());
        }
    }
}
