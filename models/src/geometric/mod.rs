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
//! O(1) ([`moments`]), searched on a coarse grid over
//! ±[`GeometricConfig::search_half_range_rad`] and refined by golden section;
//! the circle at the optimum is fitted from the points themselves
//! ([`circle`]).
//!
//! A flat floor (horseshoe section) is invariant under the projection and
//! is not on the circle, so the points in a band just above the lowest point
//! are left out; what remains is wall and ceiling.
//!
//! Where a second passage opens (a side gallery, a crossing, a chamber) the
//! rays on that side travel on into it, and a plain least-squares fit picks
//! the ψ that best hides those points. The fit is therefore robust
//! ([`robust`]): it starts on the points within
//! [`GeometricConfig::trim_range_ratio`] × the median of their distances
//! from the body's x axis (across the tunnel), then
//! [`GeometricConfig::robust_rounds`] rounds of iteratively reweighted
//! least squares weigh every point by Tukey's biweight of its distance from
//! the last circle, and the search is run again on the weighted moments.
//! The estimate reports the share of points the fit kept
//! ([`YawEstimate::inlier_fraction`]) and the RMS distance of those points
//! from C ([`YawEstimate::residual_m`]): a few millimetres to centimetres in
//! a smooth tunnel, more in a rough one or where the section is not a
//! circular arch. The executive's envelope judges both. A best ψ beyond the
//! search range (the refinement carried past the grid's edge) is refused
//! ([`GeometricError::BeyondSearch`]): the cost still fell there, so the edge
//! is no circle (a dead end filling both rings ends the search there).
//!
//! Allocation-free after [`GeometricYaw::new`]; every loop is bounded by the
//! point capacity and the fixed numbers of search steps and rounds.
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
//! assert!(e.residual_m < 0.01 && e.inlier_fraction > 0.95);
//! ```

pub mod circle;
pub mod moments;
pub mod robust;

use circle::Circle;
use moments::Moments;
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
    /// The first fit uses the points within this multiple of the median of
    /// their distances from the body's x axis (≥ 1).
    pub trim_range_ratio: f32,
    /// Rounds of reweighting after the first fit (0: a plain fit of the
    /// points within range, as the paper's).
    pub robust_rounds: usize,
    /// Tukey's cut-off, in robust scales of the distance from the circle.
    pub tukey_cutoff: f32,
    /// The robust scale is never below this, m (a smooth tunnel's residual
    /// is millimetres, and the fit must keep its points; 10 cm: at 3 cm the
    /// geometric estimator flew the `eight` up to 0.208 rad off, against
    /// 0.189 for the plain fit and 0.192 at 10 cm, docs/RESULTS.md).
    pub min_scale_m: f32,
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
            trim_range_ratio: 1.3,
            robust_rounds: 4,
            tukey_cutoff: 4.685,
            min_scale_m: 0.10,
        }
    }
}

/// One geometric estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawEstimate {
    /// Yaw of the body relative to the tunnel axis, rad.
    pub psi_d_rad: f32,
    /// RMS distance from the fitted circle C at ψd of the points the robust
    /// fit kept, weighted by their weights, m.
    pub residual_m: f32,
    /// Radius of the fitted circle, m.
    pub radius_m: f32,
    /// Centre (y, z) of the fitted circle in the section plane, m.
    pub centre_m: [f32; 2],
    /// Usable points (finite, in range, above the floor band).
    pub points_used: usize,
    /// Share of the usable points with a weight in the final fit (the rest
    /// lie off the section: an opening, an obstacle, noise).
    pub inlier_fraction: f32,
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
    /// The best fit lies beyond the searched range: the cost still fell at
    /// its edge, so the circle, if any, is at a ψ the search does not cover.
    #[error(
        "the best circle lies at ψ = {psi_rad:.3} rad, beyond the searched ±{half_range_rad:.3} rad"
    )]
    BeyondSearch {
        /// Where the refinement ended, rad.
        psi_rad: f32,
        /// The search's half range, rad.
        half_range_rad: f32,
    },
}

/// The geometric estimator and its preallocated buffers.
pub struct GeometricYaw {
    cfg: GeometricConfig,
    pts: Box<[[f32; 3]]>,
    weights: Box<[f32]>,
    scratch: Box<[f32]>,
    n: usize,
    moments: Moments,
}

impl GeometricYaw {
    /// An estimator with buffers for [`MAX_POINTS`] points.
    pub fn new(cfg: GeometricConfig) -> Self {
        Self {
            cfg,
            pts: vec![[0.0; 3]; MAX_POINTS].into_boxed_slice(),
            weights: vec![0.0; MAX_POINTS].into_boxed_slice(),
            scratch: vec![0.0; MAX_POINTS].into_boxed_slice(),
            n: 0,
            moments: Moments::default(),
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
        let needed = self.cfg.min_points;
        if self.n < needed {
            return Err(GeometricError::TooFewPoints {
                found: self.n,
                needed,
            });
        }
        let (pts, weights) = (&self.pts[..self.n], &mut self.weights[..self.n]);
        let ratio = self.cfg.trim_range_ratio.max(1.0);
        if robust::trim_by_range(pts, weights, &mut self.scratch, ratio) < needed {
            weights.fill(1.0);
        }
        let mut circle = self.search().ok_or(GeometricError::Degenerate)?;
        for _ in 0..self.cfg.robust_rounds {
            let (pts, weights) = (&self.pts[..self.n], &mut self.weights[..self.n]);
            let (c, floor) = (self.cfg.tukey_cutoff, self.cfg.min_scale_m);
            if robust::reweight(pts, &circle, weights, &mut self.scratch, c, floor) < needed {
                break;
            }
            circle = self.search().ok_or(GeometricError::Degenerate)?;
        }
        let half_range_rad = self.cfg.search_half_range_rad;
        if circle.psi_rad.abs() > f64::from(half_range_rad) {
            return Err(GeometricError::BeyondSearch {
                psi_rad: circle.psi_rad as f32,
                half_range_rad,
            });
        }
        let kept = self.weights[..self.n].iter().filter(|w| **w > 0.0).count();
        Ok(YawEstimate {
            psi_d_rad: circle.psi_rad as f32,
            residual_m: circle.rms_m as f32,
            radius_m: circle.radius_m as f32,
            centre_m: [circle.centre_m[0] as f32, circle.centre_m[1] as f32],
            points_used: self.n,
            inlier_fraction: kept as f32 / self.n as f32,
        })
    }

    /// The weighted fit's best yaw (coarse grid over the search range, then
    /// golden section around its best point) and its circle.
    fn search(&mut self) -> Option<Circle> {
        let (pts, weights) = (&self.pts[..self.n], &self.weights[..self.n]);
        self.moments.accumulate(pts, weights);
        let cost = |psi: f64| self.moments.kasa_cost(psi);
        let half = f64::from(self.cfg.search_half_range_rad);
        let steps = self.cfg.coarse_steps.max(3);
        let step = 2.0 * half / (steps - 1) as f64;
        let mut best: Option<(f64, f64)> = None;
        for i in 0..steps {
            let psi = -half + step * i as f64;
            if let Some(c) = cost(psi)
                && best.is_none_or(|(_, b)| c < b)
            {
                best = Some((psi, c));
            }
        }
        let (psi0, _) = best?;
        let psi = golden_section(
            |psi| cost(psi).unwrap_or(f64::INFINITY),
            (psi0 - step, psi0 + step),
            self.cfg.refine_iterations,
        );
        Circle::fit(pts, weights, psi)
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
}

/// The minimum of `f` on `(a, b)` by `iterations` golden-section steps.
fn golden_section(f: impl Fn(f64) -> f64, (mut a, mut b): (f64, f64), iterations: usize) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}
