//! The tunnel's longitudinal axis: samples along arc length, nearest-point queries and the
//! ψd ground truth (docs/DESIGN.md, "Tunnel frame").

use nalgebra::{Isometry3, Point3, Vector3};

/// One sample of the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSample {
    /// Arc length from the first sample, m.
    pub s_m: f64,
    /// Position on the axis, m, world frame.
    pub position: Point3<f64>,
    /// Unit tangent (direction of increasing `s_m`).
    pub tangent: Vector3<f64>,
    /// Nominal wall radius here, m (`None` when the axis came from a file without radii).
    pub radius_m: Option<f64>,
}

/// The tunnel frame at the axis point nearest to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisQuery {
    /// Arc length of the nearest axis point, m.
    pub s_m: f64,
    /// The nearest axis point, m, world frame.
    pub point: Point3<f64>,
    /// Unit tangent there.
    pub tangent: Vector3<f64>,
    /// Signed offset of the query point to the left of the axis (tunnel y), m.
    pub lateral_m: f64,
    /// Offset of the query point above the axis (tunnel z, perpendicular to the tangent), m.
    pub vertical_m: f64,
}

/// Why an axis cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AxisError {
    /// Fewer than two distinct points.
    #[error("an axis needs at least two distinct points, got {0}")]
    TooFewPoints(usize),
    /// A coordinate or radius is NaN or infinite.
    #[error("axis point {0} is not finite")]
    NonFinite(usize),
    /// The axis runs (nearly) vertically somewhere, so "left" and "up" are undefined.
    #[error("axis is too steep at s = {s_m:.2} m (|tangent z| = {tz:.3} > 0.95)")]
    TooSteep {
        /// Where, m.
        s_m: f64,
        /// Vertical component of the unit tangent.
        tz: f64,
    },
}

/// Axis samples along arc length, open (a tunnel with two ends) or closed (a circuit).
///
/// The tunnel frame at an axis point: x = tangent, y = left = normalize(ẑ × tangent),
/// z = tangent × left (up, perpendicular to the tangent).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    samples: Vec<AxisSample>,
    closed: bool,
    length_m: f64,
}

fn left_of(t: &Vector3<f64>) -> Vector3<f64> {
    Vector3::z().cross(t).normalize()
}

/// Wraps an angle to (−π, π], rad.
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

impl Axis {
    /// Builds an axis from points in order (`radii` per point, or `None`); arc length is the
    /// cumulative chord length, tangents are central differences (wrapping when `closed`).
    /// Consecutive duplicate points are dropped. For a closed axis the last point must not
    /// repeat the first: the closing segment is implied.
    pub fn from_points(
        points: &[Point3<f64>],
        radii: Option<&[f64]>,
        closed: bool,
    ) -> Result<Axis, AxisError> {
        let mut pts: Vec<(Point3<f64>, Option<f64>)> = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            let r = radii.and_then(|r| r.get(i).copied());
            if !p.coords.iter().all(|c| c.is_finite()) || r.is_some_and(|r| !r.is_finite()) {
                return Err(AxisError::NonFinite(i));
            }
            if pts.last().is_none_or(|(q, _)| (p - q).norm() > 1e-9) {
                pts.push((*p, r));
            }
        }
        if closed && pts.len() > 2 && (pts[0].0 - pts[pts.len() - 1].0).norm() <= 1e-9 {
            pts.pop();
        }
        if pts.len() < 2 {
            return Err(AxisError::TooFewPoints(pts.len()));
        }
        let n = pts.len();
        let mut samples = Vec::with_capacity(n);
        let mut s = 0.0;
        for i in 0..n {
            if i > 0 {
                s += (pts[i].0 - pts[i - 1].0).norm();
            }
            let (prev, next) = if closed {
                (pts[(i + n - 1) % n].0, pts[(i + 1) % n].0)
            } else {
                (pts[i.saturating_sub(1)].0, pts[(i + 1).min(n - 1)].0)
            };
            let tangent = (next - prev).normalize();
            if tangent.z.abs() > 0.95 {
                return Err(AxisError::TooSteep {
                    s_m: s,
                    tz: tangent.z,
                });
            }
            samples.push(AxisSample {
                s_m: s,
                position: pts[i].0,
                tangent,
                radius_m: pts[i].1,
            });
        }
        let length_m = if closed {
            s + (pts[0].0 - pts[n - 1].0).norm()
        } else {
            s
        };
        Ok(Axis {
            samples,
            closed,
            length_m,
        })
    }

    /// The samples, in order of increasing `s_m`.
    pub fn samples(&self) -> &[AxisSample] {
        &self.samples
    }

    /// Whether the axis is a closed circuit (the last sample connects to the first).
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Total length, m (for a circuit, one lap including the closing segment).
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    fn segment_count(&self) -> usize {
        if self.closed {
            self.samples.len()
        } else {
            self.samples.len() - 1
        }
    }

    fn segment(&self, i: usize) -> (&AxisSample, &AxisSample) {
        let n = self.samples.len();
        (&self.samples[i], &self.samples[(i + 1) % n])
    }

    /// Interpolated axis position, unit tangent and radius at arc length `s_m` (clamped to
    /// the ends of an open axis, wrapped on a circuit).
    pub fn at(&self, s_m: f64) -> AxisSample {
        let s = if self.closed {
            s_m.rem_euclid(self.length_m)
        } else {
            s_m.clamp(0.0, self.length_m)
        };
        let i = self
            .samples
            .partition_point(|a| a.s_m <= s)
            .saturating_sub(1);
        let i = i.min(self.segment_count() - 1);
        let (a, b) = self.segment(i);
        let seg = if self.closed && i == self.samples.len() - 1 {
            self.length_m - a.s_m
        } else {
            b.s_m - a.s_m
        };
        let u = if seg > 0.0 {
            ((s - a.s_m) / seg).clamp(0.0, 1.0)
        } else {
            0.0
        };
        interpolate(a, b, u, s)
    }

    /// The tunnel frame at the axis point nearest to `p` (projection onto the polyline of
    /// samples; exhaustive search, O(samples)).
    pub fn nearest(&self, p: &Point3<f64>) -> AxisQuery {
        let mut best = (f64::INFINITY, 0usize, 0.0f64);
        for i in 0..self.segment_count() {
            let (a, b) = self.segment(i);
            let ab = b.position - a.position;
            let len2 = ab.norm_squared();
            let u = if len2 > 0.0 {
                ((p - a.position).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d2 = (a.position + ab * u - p).norm_squared();
            if d2 < best.0 {
                best = (d2, i, u);
            }
        }
        let (_, i, u) = best;
        let (a, b) = self.segment(i);
        let seg = (b.position - a.position).norm();
        let s = a.s_m + u * seg;
        let sample = interpolate(a, b, u, s);
        let left = left_of(&sample.tangent);
        let up = sample.tangent.cross(&left);
        let d = p - sample.position;
        AxisQuery {
            s_m: sample.s_m,
            point: sample.position,
            tangent: sample.tangent,
            lateral_m: d.dot(&left),
            vertical_m: d.dot(&up),
        }
    }

    /// ψd: heading of the body x axis minus heading of the axis tangent at the axis point
    /// nearest to the body origin, wrapped to (−π, π], rad; positive when the nose points
    /// left of the axis.
    pub fn psi_d(&self, pose: &Isometry3<f64>) -> f64 {
        let q = self.nearest(&Point3::from(pose.translation.vector));
        let nose = pose.rotation * Vector3::x();
        wrap_pi(nose.y.atan2(nose.x) - q.tangent.y.atan2(q.tangent.x))
    }

    /// A pose on the axis at arc length `s_m`, body x along the tangent's heading, level
    /// (zero roll and pitch), world←body.
    pub fn pose_at(&self, s_m: f64) -> Isometry3<f64> {
        let a = self.at(s_m);
        let yaw = a.tangent.y.atan2(a.tangent.x);
        Isometry3::new(a.position.coords, Vector3::z() * yaw)
    }
}

fn interpolate(a: &AxisSample, b: &AxisSample, u: f64, s: f64) -> AxisSample {
    let t = a.tangent * (1.0 - u) + b.tangent * u;
    let tangent = if t.norm() > 1e-12 {
        t.normalize()
    } else {
        a.tangent
    };
    AxisSample {
        s_m: s,
        position: a.position + (b.position - a.position) * u,
        tangent,
        radius_m: match (a.radius_m, b.radius_m) {
            (Some(ra), Some(rb)) => Some(ra + (rb - ra) * u),
            _ => None,
        },
    }
}

/// The left unit vector of the tunnel frame for a tangent (normalize(ẑ × tangent)).
pub fn left_unit(tangent: &Vector3<f64>) -> Vector3<f64> {
    left_of(tangent)
}
