//! [`GeometricYaw`]: ψd without learning, the cross-check and fallback of the
//! CNN (paper, "Retrieving the Yaw": rotate a vertical plane about z until a
//! circle appears).
//!
//! For a candidate ψ the tunnel axis would point along (cos ψ, −sin ψ, 0) in
//! the stabilized frame (ψd > 0: nose left of the axis, docs/DESIGN.md). Projecting
//! the points of both tilted rings on the vertical plane across that
//! direction — u = x·sin ψ + y·cos ψ, v = z — gives one thin circle only at
//! the true ψ: otherwise the ceiling seen ahead and the one seen behind slide
//! apart sideways, by their axial distance times sin(ψ − ψd). The cost of ψ
//! is the residual of an algebraic (Kåsa) circle fit to the projected points,
//! scaled to metres (√(Σ algebraic² / 4r²n)); it is evaluated from moments of
//! the points up to degree 4 collected once per frame, so each candidate costs
//! O(1), searched on a coarse grid over
//! ±[`GeometricConfig::search_half_range_rad`] and refined by golden section.
//! The reported residual is the exact RMS distance to the circle at the optimum.
//!
//! A flat floor (horseshoe section) is invariant under the projection and
//! is not on the circle, so the points in a band just above the lowest point
//! are left out; what remains is wall and ceiling. The residual at the optimum
//! is the quality figure: a few millimetres to centimetres in a smooth tunnel,
//! more in a rough one or where the section is not a circular arch.
//!
//! Allocation-free after [`GeometricYaw::new`]; every loop is bounded by the
//! point capacity and the fixed numbers of search steps.
//!
//! ```
//! use tunnel_models::geometric::{GeometricConfig, GeometricYaw};
//! use tunnel_tasks::synthetic::SyntheticTunnel;
//! use tunnel_tasks::fusion::Fusion;
//! use tunnel_tasks::PointCloud;
//! let psi_d = 15f64.to_radians();
//! let scan = SyntheticTunnel::horseshoe(2.0, 1.2).with_attitude(psi_d, 0.1, -0.05).scan();
//! let mut cloud = PointCloud::new();
//! Fusion::new(&scan).step(&scan, 0.1, -0.05, &mut cloud).unwrap();
//! let mut est = GeometricYaw::new(GeometricConfig::default());
//! let e = est.estimate(cloud.top(), cloud.bottom()).unwrap();
//! assert!((e.psi_d_rad as f64 - psi_d).abs() < 0.5f64.to_radians());
//! assert!(e.residual_m < 0.01);
//! ```

use nalgebra::{Matrix3, Vector3};
use tunnel_tasks::MAX_POINTS;

/// Settings of the geometric estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricConfig {
    /// ψ is searched in [−this, +this], rad.
    pub search_half_range_rad: f32,
    /// Steps of the coarse grid over the search range (≥ 3).
    pub coarse_steps: usize,
    /// Golden-section iterations around the best grid point.
    pub refine_iterations: usize,
    /// Fewer usable points than this is an error.
    pub min_points: usize,
    /// Points farther than this from the UAV are ignored (far hits look down
    /// a possibly curved tunnel), m.
    pub max_distance_m: f32,
    /// Points lower than the lowest point plus this fraction of the height
    /// span are ignored (the floor of a horseshoe section).
    pub floor_band_fraction: f32,
}

impl Default for GeometricConfig {
    fn default() -> Self {
        Self {
            search_half_range_rad: 60f32.to_radians(),
            coarse_steps: 41,
            refine_iterations: 24,
            min_points: 30,
            max_distance_m: 15.0,
            floor_band_fraction: 0.12,
        }
    }
}

/// One geometric estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawEstimate {
    /// Yaw of the body relative to the tunnel axis, rad.
    pub psi_d_rad: f32,
    /// RMS distance of the used points from the fitted circle C at ψd, m.
    pub residual_m: f32,
    /// Radius of the fitted circle, m.
    pub radius_m: f32,
    /// Centre (y, z) of the fitted circle in the section plane, m.
    pub centre_m: [f32; 2],
    /// Points used in the fit.
    pub points_used: usize,
}

/// Why no estimate was produced.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum GeometricError {
    /// Too few finite points (after dropping far and floor points).
    #[error("too few usable points: {found} (need {needed})")]
    TooFewPoints {
        /// Usable points found.
        found: usize,
        /// Configured minimum.
        needed: usize,
    },
    /// The circle fit was degenerate for every candidate yaw.
    #[error("degenerate circle fit")]
    Degenerate,
}

/// A circle fitted to projected points.
#[derive(Clone, Copy, Debug)]
struct Fit {
    rms_m: f64,
    centre: [f64; 2],
    radius: f64,
}

/// The geometric estimator and its preallocated point buffer.
pub struct GeometricYaw {
    cfg: GeometricConfig,
    pts: Box<[[f32; 3]]>,
    n: usize,
    /// Σ x^a y^b z^c over the selected points, centred on their mean, a+b+c ≤ 4.
    moments: [[[f64; 5]; 5]; 5],
}

impl GeometricYaw {
    /// An estimator with buffers for [`MAX_POINTS`] points.
    pub fn new(cfg: GeometricConfig) -> Self {
        Self {
            cfg,
            pts: vec![[0.0; 3]; MAX_POINTS].into_boxed_slice(),
            n: 0,
            moments: [[[0.0; 5]; 5]; 5],
        }
    }

    /// The settings.
    pub fn config(&self) -> &GeometricConfig {
        &self.cfg
    }

    /// Estimates ψd from the stabilized points of the top and bottom rings
    /// (metres). Points beyond the buffer capacity are ignored.
    pub fn estimate(
        &mut self,
        top: &[[f32; 3]],
        bottom: &[[f32; 3]],
    ) -> Result<YawEstimate, GeometricError> {
        self.select(top, bottom);
        if self.n < self.cfg.min_points {
            return Err(GeometricError::TooFewPoints {
                found: self.n,
                needed: self.cfg.min_points,
            });
        }
        self.accumulate_moments();
        let half = f64::from(self.cfg.search_half_range_rad);
        let steps = self.cfg.coarse_steps.max(3);
        let step = 2.0 * half / (steps - 1) as f64;
        let mut best: Option<(f64, f64)> = None;
        for i in 0..steps {
            let psi = -half + step * i as f64;
            if let Some(cost) = self.moment_cost(psi)
                && best.is_none_or(|(_, c)| cost < c)
            {
                best = Some((psi, cost));
            }
        }
        let (psi0, _) = best.ok_or(GeometricError::Degenerate)?;
        let cost = |s: &Self, psi: f64| s.moment_cost(psi).unwrap_or(f64::INFINITY);
        // Golden section on [psi0 − step, psi0 + step].
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = (psi0 - step, psi0 + step);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (cost(self, c), cost(self, d));
        for _ in 0..self.cfg.refine_iterations {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = cost(self, c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = cost(self, d);
            }
        }
        let psi = 0.5 * (a + b);
        let f = self.fit(psi).ok_or(GeometricError::Degenerate)?;
        Ok(YawEstimate {
            psi_d_rad: psi as f32,
            residual_m: f.rms_m as f32,
            radius_m: f.radius as f32,
            centre_m: [f.centre[0] as f32, f.centre[1] as f32],
            points_used: self.n,
        })
    }

    /// Copies the usable points (finite, near enough, above the floor band)
    /// into the buffer.
    fn select(&mut self, top: &[[f32; 3]], bottom: &[[f32; 3]]) {
        let max_d2 = self.cfg.max_distance_m * self.cfg.max_distance_m;
        let usable = |p: &&[f32; 3]| {
            p.iter().all(|v| v.is_finite()) && p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= max_d2
        };
        let (mut zmin, mut zmax) = (f32::INFINITY, f32::NEG_INFINITY);
        for p in top.iter().chain(bottom).filter(usable) {
            zmin = zmin.min(p[2]);
            zmax = zmax.max(p[2]);
        }
        let z_cut = zmin + self.cfg.floor_band_fraction * (zmax - zmin);
        self.n = 0;
        for (dst, p) in self.pts.iter_mut().zip(
            top.iter()
                .chain(bottom)
                .filter(usable)
                .filter(|p| p[2] >= z_cut),
        ) {
            *dst = *p;
            self.n += 1;
        }
    }

    /// Fills `moments` from the selected points.
    fn accumulate_moments(&mut self) {
        let pts = &self.pts[..self.n];
        let n = pts.len().max(1) as f64;
        let mut mean = [0.0f64; 3];
        for p in pts {
            for (m, v) in mean.iter_mut().zip(p) {
                *m += f64::from(*v);
            }
        }
        mean.iter_mut().for_each(|m| *m /= n);
        let mut mo = [[[0.0f64; 5]; 5]; 5];
        for p in pts {
            let pw = |v: f64| [1.0, v, v * v, v * v * v, v * v * v * v];
            let (px, py, pz) = (
                pw(f64::from(p[0]) - mean[0]),
                pw(f64::from(p[1]) - mean[1]),
                pw(f64::from(p[2]) - mean[2]),
            );
            for a in 0..5 {
                for b in 0..5 - a {
                    let xy = px[a] * py[b];
                    for c in 0..5 - a - b {
                        mo[a][b][c] += xy * pz[c];
                    }
                }
            }
        }
        self.moments = mo;
    }

    /// The Kåsa fit's cost at candidate yaw `psi` from the moments alone
    /// (O(1) in the number of points): √(algebraic residual / (4 r² n)),
    /// which approximates the RMS geometric residual in metres.
    fn moment_cost(&self, psi: f64) -> Option<f64> {
        let (s, c) = psi.sin_cos();
        const BINOM: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        let (sp, cp) = (
            [1.0, s, s * s, s * s * s, s * s * s * s],
            [1.0, c, c * c, c * c * c, c * c * c * c],
        );
        // Σ u^i v^j with u = x·s + y·c, v = z (centred).
        let uv = |i: usize, j: usize| -> f64 {
            (0..=i)
                .map(|k| BINOM[i][k] * sp[k] * cp[i - k] * self.moments[k][i - k][j])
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

    /// Kåsa circle fit of the points projected across candidate yaw `psi`.
    fn fit(&self, psi: f64) -> Option<Fit> {
        let (s, c) = psi.sin_cos();
        let pts = &self.pts[..self.n];
        let proj = |p: &[f32; 3]| (f64::from(p[0]) * s + f64::from(p[1]) * c, f64::from(p[2]));
        // Centre the data on its mean for conditioning.
        let (mut mu, mut mv) = (0.0, 0.0);
        for p in pts {
            let (u, v) = proj(p);
            mu += u;
            mv += v;
        }
        let n = pts.len() as f64;
        let (mu, mv) = (mu / n, mv / n);
        // Minimise Σ (w + D·u + E·v + F)², w = u² + v².
        let mut m = Matrix3::<f64>::zeros();
        let mut r = Vector3::<f64>::zeros();
        for p in pts {
            let (u, v) = proj(p);
            let (u, v) = (u - mu, v - mv);
            let w = u * u + v * v;
            let a = Vector3::new(u, v, 1.0);
            m += a * a.transpose();
            r -= a * w;
        }
        let sol = m.cholesky()?.solve(&r);
        let (cu, cv) = (-sol[0] / 2.0, -sol[1] / 2.0);
        let r2 = cu * cu + cv * cv - sol[2];
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let radius = r2.sqrt();
        let mut sse = 0.0;
        for p in pts {
            let (u, v) = proj(p);
            let e = ((u - mu - cu).hypot(v - mv - cv)) - radius;
            sse += e * e;
        }
        Some(Fit {
            rms_m: (sse / n).sqrt(),
            centre: [cu + mu, cv + mv],
            radius,
        })
    }
}
