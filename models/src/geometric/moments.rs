//! Weighted moments of the selected points up to degree 4, from which the
//! Kåsa circle fit's cost at any candidate yaw follows in O(1): the
//! projection u = x·sin ψ + y·cos ψ, v = z is linear in (x, y, z), so every
//! Σ w·u^i·v^j is a binomial sum of Σ w·x^a·y^b·z^c.
//!
//! ```
//! use tunnel_models::geometric::moments::Moments;
//! // Eight points on a circle of radius 2 about the axis x (ψ = 0: u = y).
//! let pts: Vec<[f32; 3]> = (0..8)
//!     .map(|k| {
//!         let a = k as f32 * std::f32::consts::FRAC_PI_4;
//!         [0.0, 2.0 * a.cos(), 2.0 * a.sin()]
//!     })
//!     .collect();
//! let mut m = Moments::default();
//! m.accumulate(&pts, &[1.0; 8]);
//! assert!(m.kasa_cost(0.0).unwrap() < 1e-6);
//! ```

use nalgebra::{Matrix3, Vector3};

/// Σ w·x^a·y^b·z^c over the points, centred on their weighted mean, a+b+c ≤ 4.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    m: [[[f64; 5]; 5]; 5],
}

/// Powers 0..=4 of `v`.
fn powers(v: f64) -> [f64; 5] {
    [1.0, v, v * v, v * v * v, v * v * v * v]
}

impl Moments {
    /// Collects the moments of `pts` weighted by `weights` (pairs beyond the
    /// shorter of the two are ignored; a zero weight leaves a point out).
    pub fn accumulate(&mut self, pts: &[[f32; 3]], weights: &[f32]) {
        let mut mean = [0.0f64; 3];
        let mut total = 0.0f64;
        for (p, &w) in pts.iter().zip(weights) {
            for (m, v) in mean.iter_mut().zip(p) {
                *m += f64::from(w) * f64::from(*v);
            }
            total += f64::from(w);
        }
        mean.iter_mut()
            .for_each(|m| *m /= total.max(f64::MIN_POSITIVE));
        let mut mo = [[[0.0f64; 5]; 5]; 5];
        for (p, &w) in pts.iter().zip(weights).filter(|(_, w)| **w > 0.0) {
            let px = powers(f64::from(p[0]) - mean[0]);
            let py = powers(f64::from(p[1]) - mean[1]);
            let pz = powers(f64::from(p[2]) - mean[2]);
            for a in 0..5 {
                for b in 0..5 - a {
                    let wxy = f64::from(w) * px[a] * py[b];
                    for c in 0..5 - a - b {
                        mo[a][b][c] += wxy * pz[c];
                    }
                }
            }
        }
        self.m = mo;
    }

    /// The Kåsa fit's cost at candidate yaw `psi`:
    /// √(algebraic residual / (4 r² Σw)), which approximates the weighted
    /// RMS distance to the circle in metres. `None` when the fit is
    /// degenerate (too few weighted points, or no real circle).
    pub fn kasa_cost(&self, psi: f64) -> Option<f64> {
        const BINOM: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        let (s, c) = psi.sin_cos();
        let (sp, cp) = (powers(s), powers(c));
        // Σ w·u^i·v^j with u = x·s + y·c, v = z (centred).
        let uv = |i: usize, j: usize| -> f64 {
            (0..=i)
                .map(|k| BINOM[i][k] * sp[k] * cp[i - k] * self.m[k][i - k][j])
                .sum()
        };
        let n = uv(0, 0);
        let (su, sv) = (uv(1, 0), uv(0, 1));
        let (suu, suv, svv) = (uv(2, 0), uv(1, 1), uv(0, 2));
        let suw = uv(3, 0) + uv(1, 2);
        let svw = uv(2, 1) + uv(0, 3);
        let sw = suu + svv;
        let sww = uv(4, 0) + 2.0 * uv(2, 2) + uv(0, 4);
        let m = Matrix3::new(suu, suv, su, suv, svv, sv, su, sv, n);
        let rhs = Vector3::new(-suw, -svw, -sw);
        let p = m.cholesky()?.solve(&rhs);
        let residual = (sww - p.dot(&rhs)).max(0.0);
        let (cu, cv) = (-p[0] / 2.0, -p[1] / 2.0);
        let r2 = cu * cu + cv * cv - p[2];
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        Some((residual / (4.0 * r2 * n)).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(radius: f32, x: f32, count: usize) -> Vec<[f32; 3]> {
        (0..count)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / count as f32;
                [x, radius * a.cos() + 0.3, radius * a.sin() - 0.2]
            })
            .collect()
    }

    #[test]
    fn a_zero_weight_leaves_a_point_out() {
        let mut pts = ring(2.0, 0.0, 24);
        let clean = {
            let mut m = Moments::default();
            m.accumulate(&pts, &[1.0; 24]);
            m.kasa_cost(0.0).unwrap()
        };
        pts.push([0.0, 9.0, 9.0]);
        let mut weights = vec![1.0; 25];
        let mut m = Moments::default();
        m.accumulate(&pts, &weights);
        let polluted = m.kasa_cost(0.0).unwrap();
        weights[24] = 0.0;
        m.accumulate(&pts, &weights);
        let weighted = m.kasa_cost(0.0).unwrap();
        assert!(polluted > 0.1, "{polluted}");
        assert!((weighted - clean).abs() < 1e-9, "{weighted} vs {clean}");
    }

    #[test]
    fn the_cost_is_lowest_across_the_axis() {
        // Two rings 2 m apart along x: only ψ = 0 stacks them on one circle.
        let mut pts = ring(2.0, -1.0, 36);
        pts.extend(ring(2.0, 1.0, 36));
        let mut m = Moments::default();
        m.accumulate(&pts, &[1.0; 72]);
        let at = |psi: f64| m.kasa_cost(psi).unwrap();
        assert!(at(0.0) < 1e-6);
        assert!(at(0.2) > 100.0 * at(0.0).max(1e-9));
        assert!(at(-0.2) > 100.0 * at(0.0).max(1e-9));
    }

    #[test]
    fn no_weight_is_no_circle() {
        let pts = ring(2.0, 0.0, 12);
        let mut m = Moments::default();
        m.accumulate(&pts, &[0.0; 12]);
        assert_eq!(m.kasa_cost(0.3), None);
    }
}
