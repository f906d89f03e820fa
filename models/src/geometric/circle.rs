//! The circle C of one candidate yaw: the points projected on the vertical
//! plane across the axis, u = x·sin ψ + y·cos ψ, v = z, and a weighted Kåsa
//! fit, minimising Σ w·(u² + v² + D·u + E·v + F)² by its 3×3 normal
//! equations (Cholesky, on data centred on the weighted mean).
//!
//! ```
//! use tunnel_models::geometric::circle::Circle;
//! let pts: Vec<[f32; 3]> = (0..16)
//!     .map(|k| {
//!         let a = k as f32 * std::f32::consts::TAU / 16.0;
//!         [0.0, 1.5 * a.cos() - 0.4, 1.5 * a.sin()]
//!     })
//!     .collect();
//! let c = Circle::fit(&pts, &[1.0; 16], 0.0).unwrap();
//! assert!((c.radius_m - 1.5).abs() < 1e-5 && (c.centre_m[0] + 0.4).abs() < 1e-5);
//! assert!(c.distance_m(c.project(&pts[3])).abs() < 1e-6);
//! ```

use nalgebra::{Matrix3, Vector3};

/// Point `p` (stabilized frame) projected across the candidate yaw whose
/// `(sin ψ, cos ψ)` is `(s, c)`: (u, v), m.
pub fn project(p: &[f32; 3], (s, c): (f64, f64)) -> (f64, f64) {
    (f64::from(p[0]) * s + f64::from(p[1]) * c, f64::from(p[2]))
}

/// The weighted mean (u, v) of `pts` projected across `sc` (`(sin ψ, cos ψ)`)
/// and their total weight; `None` without weight. Points of zero weight are
/// left out.
pub fn weighted_mean(
    pts: &[[f32; 3]],
    weights: &[f32],
    sc: (f64, f64),
) -> Option<((f64, f64), f64)> {
    let (mut mu, mut mv, mut total) = (0.0, 0.0, 0.0);
    for (p, &w) in pts.iter().zip(weights).filter(|(_, w)| **w > 0.0) {
        let (u, v) = project(p, sc);
        mu += f64::from(w) * u;
        mv += f64::from(w) * v;
        total += f64::from(w);
    }
    (total > 0.0).then(|| ((mu / total, mv / total), total))
}

/// A circle in the section plane at one candidate yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// The candidate yaw the points were projected across, rad.
    pub psi_rad: f64,
    /// Centre (u, v), m.
    pub centre_m: [f64; 2],
    /// Radius, m.
    pub radius_m: f64,
    /// √(Σ w·d² / Σ w), d the distance of a point from the circle, m.
    pub rms_m: f64,
}

impl Circle {
    /// The weighted Kåsa fit of `pts` projected across `psi`; `None` when it
    /// is degenerate (too little weight, collinear points, no real circle).
    pub fn fit(pts: &[[f32; 3]], weights: &[f32], psi: f64) -> Option<Self> {
        let sc = psi.sin_cos();
        let (mean, total) = weighted_mean(pts, weights, sc)?;
        let mut m = Matrix3::<f64>::zeros();
        let mut r = Vector3::<f64>::zeros();
        for (p, &w) in pts.iter().zip(weights).filter(|(_, w)| **w > 0.0) {
            let (u, v) = project(p, sc);
            let (u, v) = (u - mean.0, v - mean.1);
            let a = Vector3::new(u, v, 1.0);
            m += f64::from(w) * a * a.transpose();
            r -= f64::from(w) * (u * u + v * v) * a;
        }
        let sol = m.cholesky()?.solve(&r);
        Self::of_coefficients(psi, [sol[0], sol[1], sol[2]], mean, pts, weights, total)
    }

    /// The circle u² + v² + D·u + E·v + F = 0 of `[D, E, F]`, solved on the
    /// points centred on `mean`, with the weighted RMS distance of `pts`
    /// (total weight `total`) from it; `None` when it is no real circle.
    pub fn of_coefficients(
        psi: f64,
        [d, e, f]: [f64; 3],
        mean: (f64, f64),
        pts: &[[f32; 3]],
        weights: &[f32],
        total: f64,
    ) -> Option<Self> {
        let sc = psi.sin_cos();
        let (cu, cv) = (-d / 2.0, -e / 2.0);
        let r2 = cu * cu + cv * cv - f;
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let mut c = Self {
            psi_rad: psi,
            centre_m: [cu + mean.0, cv + mean.1],
            radius_m: r2.sqrt(),
            rms_m: 0.0,
        };
        let sse: f64 = pts
            .iter()
            .zip(weights)
            .filter(|(_, w)| **w > 0.0)
            .map(|(p, &w)| f64::from(w) * c.distance_m(project(p, sc)).powi(2))
            .sum();
        c.rms_m = (sse / total).sqrt();
        Some(c)
    }

    /// Point `p` projected across this circle's yaw: (u, v), m.
    pub fn project(&self, p: &[f32; 3]) -> (f64, f64) {
        project(p, self.psi_rad.sin_cos())
    }

    /// Signed distance of projected point `(u, v)` from the circle
    /// (positive outside), m.
    pub fn distance_m(&self, (u, v): (f64, f64)) -> f64 {
        (u - self.centre_m[0]).hypot(v - self.centre_m[1]) - self.radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_leave_points_out_of_the_fit() {
        let mut pts: Vec<[f32; 3]> = (0..20)
            .map(|k| {
                let a = k as f32 * 0.3;
                [0.0, 2.0 * a.cos(), 2.0 * a.sin() + 0.5]
            })
            .collect();
        pts.push([0.0, 7.0, 0.5]);
        let mut w = vec![1.0; 21];
        let polluted = Circle::fit(&pts, &w, 0.0).unwrap();
        w[20] = 0.0;
        let clean = Circle::fit(&pts, &w, 0.0).unwrap();
        assert!(polluted.rms_m > 0.3, "{polluted:?}");
        assert!(
            clean.rms_m < 1e-6 && (clean.radius_m - 2.0).abs() < 1e-6,
            "{clean:?}"
        );
        assert!((clean.distance_m(clean.project(&pts[20])) - 5.0).abs() < 1e-6);
    }

    #[test]
    fn degenerate_inputs_give_no_circle() {
        let line: Vec<[f32; 3]> = (0..10).map(|k| [0.0, k as f32, 0.0]).collect();
        assert_eq!(Circle::fit(&line, &[1.0; 10], 0.0), None);
        assert_eq!(Circle::fit(&line, &[0.0; 10], 0.0), None);
        assert_eq!(Circle::fit(&[], &[], 0.0), None);
    }
}
