//! The CNN's output calibration: a monotone odd piecewise-linear map from the
//! network's raw ψd (`output · output_scale_rad`) to the ψd it reports.
//!
//! A network trained with MSE answers near zero with less than the truth (the
//! shipped one with about 0.65 of it for |ψd| < 0.11 rad in flight): its
//! answer is a shrunk version of ψd, and the yaw loop's effective gain is
//! kψ times that shrinkage. The map undoes it. It is fitted offline
//! (`tunnel calibrate-yaw`) as the forward model of the raw output against
//! the true ψd on poses of the training generator, then inverted, so that
//! the calibrated estimate has slope 1 against ψd (fitting ψd against the raw
//! output instead would shrink again, by the squared correlation).
//!
//! The map is stored in the weights manifest as its knots on the positive
//! side, `raw_rad` → `psi_rad`, both starting at 0 and strictly increasing;
//! negative outputs are mirrored (odd), and beyond the last knot the last
//! segment's slope continues. [`Calibration::check`] refuses knots that are
//! non-finite, non-monotone, too many, or whose segment slopes lie outside
//! [`MIN_SLOPE`]..=[`MAX_SLOPE`]; [`OutputMap`] is the checked map the frame
//! path applies, in a fixed-size array, without allocating.
//!
//! ```
//! use tunnel_models::calibration::{Calibration, OutputMap};
//!
//! let cal = Calibration {
//!     raw_rad: vec![0.0, 0.1, 0.5],
//!     psi_rad: vec![0.0, 0.15, 0.6],
//!     ..Default::default()
//! };
//! let map = OutputMap::new(&cal)?;
//! assert!((map.apply(0.05) - 0.075).abs() < 1e-6);
//! assert!((map.apply(-0.3) + 0.375).abs() < 1e-6);
//! # Ok::<(), tunnel_models::calibration::CalibrationError>(())
//! ```

use serde::{Deserialize, Serialize};

/// Largest number of knots (the origin included).
pub const MAX_KNOTS: usize = 16;

/// Smallest slope of a segment of the map: below it the map would throw the
/// network's answer away.
pub const MIN_SLOPE: f64 = 0.25;

/// Largest slope of a segment of the map: above it the map would amplify the
/// network's noise more than any calibration should.
pub const MAX_SLOPE: f64 = 4.0;

/// The calibration as stored in the manifest: knots and how they were made.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Raw network ψd at the knots, rad: 0 first, strictly increasing.
    pub raw_rad: Vec<f64>,
    /// Calibrated ψd at the knots, rad: 0 first, strictly increasing.
    pub psi_rad: Vec<f64>,
    /// The command that fitted it.
    #[serde(default)]
    pub command: String,
    /// Seed of the calibration poses.
    #[serde(default)]
    pub seed: u64,
    /// Number of calibration poses.
    #[serde(default)]
    pub samples: usize,
    /// Date of the fit (ISO 8601).
    #[serde(default)]
    pub date: String,
    /// Free text: the poses, the fit and its figures.
    #[serde(default)]
    pub method: String,
}

/// Why a calibration is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The two knot lists differ in length, or hold fewer than 2 or more than
    /// [`MAX_KNOTS`] knots.
    #[error(
        "calibration has {raw} raw and {psi} ψd knots; it needs the same number, 2 to {MAX_KNOTS}"
    )]
    Count {
        /// Knots of `raw_rad`.
        raw: usize,
        /// Knots of `psi_rad`.
        psi: usize,
    },
    /// A knot is NaN or infinite.
    #[error("calibration knot {index} ({raw} → {psi}) is not finite")]
    NonFinite {
        /// Index of the knot.
        index: usize,
        /// Its raw value.
        raw: f64,
        /// Its ψd.
        psi: f64,
    },
    /// The first knot is not the origin (the map must be odd).
    #[error("calibration must start at 0 → 0 (it is odd), not {raw} → {psi}")]
    Origin {
        /// First raw value.
        raw: f64,
        /// First ψd.
        psi: f64,
    },
    /// The knots do not increase strictly, or a segment's slope is outside
    /// [`MIN_SLOPE`]..=[`MAX_SLOPE`].
    #[error(
        "calibration segment {index} has slope {slope} (knots must increase strictly, slopes {MIN_SLOPE} to {MAX_SLOPE})"
    )]
    Slope {
        /// Index of the segment (from knot `index` to `index + 1`).
        index: usize,
        /// Its slope (ψd over raw).
        slope: f64,
    },
}

impl Calibration {
    /// Checks the knots (see the module docs).
    pub fn check(&self) -> Result<(), CalibrationError> {
        let (raw, psi) = (&self.raw_rad, &self.psi_rad);
        if raw.len() != psi.len() || raw.len() < 2 || raw.len() > MAX_KNOTS {
            return Err(CalibrationError::Count {
                raw: raw.len(),
                psi: psi.len(),
            });
        }
        for (index, (&r, &p)) in raw.iter().zip(psi).enumerate() {
            if !(r.is_finite() && p.is_finite()) {
                return Err(CalibrationError::NonFinite {
                    index,
                    raw: r,
                    psi: p,
                });
            }
        }
        if raw[0] != 0.0 || psi[0] != 0.0 {
            return Err(CalibrationError::Origin {
                raw: raw[0],
                psi: psi[0],
            });
        }
        for index in 0..raw.len() - 1 {
            let (dr, dp) = (raw[index + 1] - raw[index], psi[index + 1] - psi[index]);
            let slope = dp / dr;
            if !(dr > 0.0 && dp > 0.0 && (MIN_SLOPE..=MAX_SLOPE).contains(&slope)) {
                return Err(CalibrationError::Slope { index, slope });
            }
        }
        Ok(())
    }

    /// ψd for raw output `raw` (f64; the reference [`OutputMap::apply`] is
    /// held to). The knots must have passed [`Calibration::check`].
    pub fn apply(&self, raw: f64) -> f64 {
        let (r, p) = (&self.raw_rad, &self.psi_rad);
        let n = r.len().min(p.len());
        if n < 2 {
            return raw;
        }
        let a = raw.abs();
        let i = (1..n).find(|&i| a <= r[i]).unwrap_or(n - 1);
        let y = p[i - 1] + (a - r[i - 1]) * (p[i] - p[i - 1]) / (r[i] - r[i - 1]);
        y.copysign(raw)
    }

    /// Raw output for calibrated ψd `psi`: the inverse of
    /// [`Calibration::apply`] (for tools that shift the network's output by
    /// a calibrated angle).
    pub fn invert(&self, psi: f64) -> f64 {
        Calibration {
            raw_rad: self.psi_rad.clone(),
            psi_rad: self.raw_rad.clone(),
            ..Default::default()
        }
        .apply(psi)
    }

    /// The slope of the map at the origin (its first segment).
    pub fn slope_at_zero(&self) -> f64 {
        match (self.raw_rad.get(1), self.psi_rad.get(1)) {
            (Some(r), Some(p)) => p / r,
            _ => 1.0,
        }
    }
}

/// The checked map of the frame path: at most [`MAX_KNOTS`] knots in a
/// fixed-size array; the identity when the manifest has no calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputMap {
    /// Knots (raw, ψd), `len` used; unused ones repeat nothing.
    knots: [(f32, f32); MAX_KNOTS],
    /// Knots in use; 0 for the identity.
    len: usize,
}

impl Default for OutputMap {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl OutputMap {
    /// The map of a manifest without calibration.
    pub const IDENTITY: Self = Self {
        knots: [(0.0, 0.0); MAX_KNOTS],
        len: 0,
    };

    /// The map of `cal`, checked ([`Calibration::check`]).
    pub fn new(cal: &Calibration) -> Result<Self, CalibrationError> {
        cal.check()?;
        let mut knots = [(0.0f32, 0.0f32); MAX_KNOTS];
        for (k, (&r, &p)) in knots.iter_mut().zip(cal.raw_rad.iter().zip(&cal.psi_rad)) {
            *k = (r as f32, p as f32);
        }
        Ok(Self {
            knots,
            len: cal.raw_rad.len(),
        })
    }

    /// Whether this is the identity (no calibration).
    pub fn is_identity(&self) -> bool {
        self.len < 2
    }

    /// ψd for the raw output `raw`, rad: interpolated between the knots of
    /// |raw| and given raw's sign; beyond the last knot the last segment's
    /// slope continues; NaN stays NaN. At most [`MAX_KNOTS`] steps, no
    /// allocation, no panic.
    #[inline]
    pub fn apply(&self, raw: f32) -> f32 {
        let used = self.knots.get(..self.len).unwrap_or(&[]);
        let [first, second, ..] = *used else {
            return raw;
        };
        if raw.is_nan() {
            return raw;
        }
        let a = raw.abs();
        let mut seg = (first, second);
        for w in used.windows(2) {
            seg = (w[0], w[1]);
            if a <= w[1].0 {
                break;
            }
        }
        let ((r0, p0), (r1, p1)) = seg;
        let y = p0 + (a - r0) * ((p1 - p0) / (r1 - r0));
        y.copysign(raw)
    }
}

/// Least-squares slope of `estimate` against `truth` (with an intercept) over
/// the pairs with both finite: cov(truth, estimate) / var(truth);
/// NaN with fewer than 10 pairs or no spread in the truth.
pub fn slope(pairs: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    let (mut n, mut st, mut se, mut stt, mut ste) = (0usize, 0.0, 0.0, 0.0, 0.0);
    for (t, e) in pairs
        .into_iter()
        .filter(|(t, e)| t.is_finite() && e.is_finite())
    {
        n += 1;
        st += t;
        se += e;
        stt += t * t;
        ste += t * e;
    }
    let nf = n as f64;
    let var = stt - st * st / nf;
    // Rounding leaves a truth without spread a variance of about 1e-17 of
    // its sum of squares, not 0.
    if n < 10 || var.is_nan() || var <= 1e-12 * stt {
        return f64::NAN;
    }
    (ste - st * se / nf) / var
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cal(raw: &[f64], psi: &[f64]) -> Calibration {
        Calibration {
            raw_rad: raw.to_vec(),
            psi_rad: psi.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn the_map_is_odd_monotone_and_interpolates_its_knots() {
        let c = cal(&[0.0, 0.05, 0.12, 0.4], &[0.0, 0.08, 0.17, 0.45]);
        let m = OutputMap::new(&c).unwrap();
        for (&r, &p) in c.raw_rad.iter().zip(&c.psi_rad) {
            assert!((f64::from(m.apply(r as f32)) - p).abs() < 1e-6, "{r} → {p}");
            assert!((f64::from(m.apply(-r as f32)) + p).abs() < 1e-6);
        }
        // Halfway along the second segment.
        assert!((m.apply(0.085) - 0.125).abs() < 1e-6);
        // Beyond the last knot the last slope (0.28 / 0.28 = 1) continues.
        assert!((m.apply(0.9) - 0.95).abs() < 1e-5, "{}", m.apply(0.9));
        let mut last = f32::NEG_INFINITY;
        for i in -2000..=2000 {
            let y = m.apply(i as f32 * 0.0005);
            assert!(y > last, "not increasing at {i}");
            last = y;
            let f = c.apply(f64::from(i as f32 * 0.0005));
            assert!((f64::from(y) - f).abs() < 1e-5, "f32 {y} against f64 {f}");
        }
        assert!(m.apply(f32::NAN).is_nan());
        assert_eq!(m.apply(0.0), 0.0);
        assert!(!m.is_identity());
    }

    #[test]
    fn invert_undoes_apply() {
        let c = cal(&[0.0, 0.05, 0.12, 0.4], &[0.0, 0.08, 0.17, 0.45]);
        for x in [-0.7, -0.1, -0.01, 0.0, 0.03, 0.2, 0.6] {
            assert!((c.invert(c.apply(x)) - x).abs() < 1e-12, "{x}");
        }
        assert!((c.slope_at_zero() - 1.6).abs() < 1e-12);
    }

    #[test]
    fn identity_passes_values_through() {
        let m = OutputMap::IDENTITY;
        assert!(m.is_identity());
        for x in [-0.5f32, 0.0, 1e-3, 0.7] {
            assert_eq!(m.apply(x), x);
        }
    }

    #[test]
    fn absurd_calibrations_are_refused_with_their_reason() {
        let bad = [
            (cal(&[0.0], &[0.0]), "2 to 16"),
            (cal(&[0.0, 0.1], &[0.0, 0.1, 0.2]), "same number"),
            (cal(&[0.0; 17], &[0.0; 17]), "2 to 16"),
            (cal(&[0.0, f64::NAN], &[0.0, 0.1]), "not finite"),
            (cal(&[0.0, 0.1], &[0.0, f64::INFINITY]), "not finite"),
            (cal(&[0.01, 0.1], &[0.0, 0.1]), "start at 0"),
            (cal(&[0.0, 0.1, 0.2], &[0.0, 0.1, 0.05]), "segment 1"),
            (cal(&[0.0, 0.1, 0.1], &[0.0, 0.1, 0.2]), "segment 1"),
            (cal(&[0.0, 0.1], &[0.0, 1.0]), "slope 10"),
            (cal(&[0.0, 0.1], &[0.0, 0.01]), "segment 0"),
        ];
        for (c, says) in bad {
            let e = OutputMap::new(&c).expect_err("absurd calibration accepted");
            assert!(e.to_string().contains(says), "{e} (wanted {says:?})");
        }
        assert!(OutputMap::new(&cal(&[0.0, 0.1], &[0.0, 0.15])).is_ok());
    }
}
