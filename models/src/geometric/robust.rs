//! Weights that keep a gallery mouth, a crossing or a chamber out of the
//! circle fit: where a second passage opens, the rays on that side travel
//! on into it and their points are nowhere near the section's circle, which
//! a plain least-squares fit follows (and then picks a wrong ψd to make
//! them fit).
//!
//! - [`trim_by_range`] starts the fit on the points no farther across from
//!   the UAV than a multiple of their median (the mouth's points are far).
//! - [`reweight`] then weighs each point by Tukey's biweight of its distance
//!   from the fitted circle, in units of a robust scale (1.4826 × the median
//!   distance of the points kept so far, never below a floor): iteratively
//!   reweighted least squares, in which points beyond the cut-off weigh
//!   nothing.
//!
//! ```
//! use tunnel_models::geometric::robust::{median, tukey};
//! assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
//! assert_eq!(tukey(0.0, 1.0), 1.0);
//! assert_eq!(tukey(1.5, 1.0), 0.0);
//! ```

use super::circle::{Circle, project};

/// The median of `values` (reordered in place; the upper median of an even
/// count), NaN when empty or when any value is NaN.
pub fn median(values: &mut [f32]) -> f32 {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return f32::NAN;
    }
    let mid = values.len() / 2;
    *values.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// Tukey's biweight of a residual `e` at cut-off `k`: (1 − (e/k)²)² for
/// |e| < k, else 0.
pub fn tukey(e: f32, k: f32) -> f32 {
    let t = e / k;
    if t.abs() < 1.0 {
        (1.0 - t * t) * (1.0 - t * t)
    } else {
        0.0
    }
}

/// Sets `weights` to 1 for the points within `ratio` × the median of their
/// distances from the body's x axis (√(y² + z²): across a tunnel the UAV
/// flies along, whatever their reach ahead) and to 0 beyond; `scratch` (at
/// least as long as `pts`) is overwritten. Returns the number weighted 1.
pub fn trim_by_range(
    pts: &[[f32; 3]],
    weights: &mut [f32],
    scratch: &mut [f32],
    ratio: f32,
) -> usize {
    let range = |p: &[f32; 3]| p[1].hypot(p[2]);
    let n = pts.len().min(weights.len()).min(scratch.len());
    for (s, p) in scratch.iter_mut().zip(pts) {
        *s = range(p);
    }
    let limit = ratio * median(&mut scratch[..n]);
    let mut kept = 0;
    for (w, p) in weights.iter_mut().zip(&pts[..n]) {
        *w = f32::from(u8::from(range(p) <= limit));
        kept += usize::from(*w > 0.0);
    }
    kept
}

/// Tukey weights of `pts` against `circle`, at cut-off `c` robust scales;
/// the scale is 1.4826 × the median distance from the circle of the points
/// the last weights kept (those above zero; all points when none), at least
/// `min_scale_m`: an opening's points, however many, do not widen it.
/// `scratch` (at least as long as `pts`) is overwritten. Returns the number
/// of points with a weight above zero.
pub fn reweight(
    pts: &[[f32; 3]],
    circle: &Circle,
    weights: &mut [f32],
    scratch: &mut [f32],
    c: f32,
    min_scale_m: f32,
) -> usize {
    let n = pts.len().min(weights.len()).min(scratch.len());
    let sc = circle.psi_rad.sin_cos();
    let mut kept = 0;
    for (w, p) in weights.iter_mut().zip(&pts[..n]) {
        let d = circle.distance_m(project(p, sc)).abs() as f32;
        if *w > 0.0
            && let Some(s) = scratch.get_mut(kept)
        {
            *s = d;
            kept += 1;
        }
        *w = d;
    }
    if kept == 0 {
        scratch[..n].copy_from_slice(&weights[..n]);
        kept = n;
    }
    let k = c * (1.4826 * median(&mut scratch[..kept])).max(min_scale_m);
    let mut inliers = 0;
    for w in &mut weights[..n] {
        *w = tukey(*w, k);
        inliers += usize::from(*w > 0.0);
    }
    inliers
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of radius 2 about the x axis, with `far` points 6 m out on +y.
    fn ring_with_mouth(far: usize) -> Vec<[f32; 3]> {
        let mut pts: Vec<[f32; 3]> = (0..40)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / 40.0;
                [0.0, 2.0 * a.cos(), 2.0 * a.sin()]
            })
            .collect();
        pts.extend((0..far).map(|k| [0.0, 6.0, k as f32 * 0.1]));
        pts
    }

    #[test]
    fn the_median_ignores_order_and_refuses_nan() {
        assert_eq!(median(&mut [5.0, 1.0, 4.0, 2.0]), 4.0);
        assert_eq!(median(&mut [7.0]), 7.0);
        assert!(median(&mut []).is_nan());
        assert!(median(&mut [1.0, f32::NAN, 2.0]).is_nan());
    }

    #[test]
    fn tukey_falls_from_one_to_zero_at_the_cut_off() {
        assert!(tukey(0.5, 1.0) > tukey(0.9, 1.0));
        assert!(tukey(-0.5, 1.0) == tukey(0.5, 1.0));
        assert_eq!(tukey(1.0, 1.0), 0.0);
        assert_eq!(tukey(f32::NAN, 1.0), 0.0);
    }

    #[test]
    fn far_points_are_trimmed_and_the_ring_kept() {
        let pts = ring_with_mouth(10);
        let (mut w, mut s) = (vec![0.0; 50], vec![0.0; 50]);
        assert_eq!(trim_by_range(&pts, &mut w, &mut s, 1.3), 40);
        assert!(w[..40].iter().all(|&v| v == 1.0) && w[40..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn points_off_the_circle_weigh_nothing() {
        let pts = ring_with_mouth(10);
        let circle = Circle::fit(&pts[..40], &[1.0; 40], 0.0).unwrap();
        let (mut w, mut s) = (vec![0.0; 50], vec![0.0; 50]);
        assert_eq!(reweight(&pts, &circle, &mut w, &mut s, 4.685, 0.03), 40);
        assert!(w[..40].iter().all(|&v| v > 0.99), "{w:?}");
        assert!(w[40..].iter().all(|&v| v == 0.0), "{w:?}");
    }
}
