//! The pieces of free space whose union is a network: straight passage segments and
//! chambers, each with a 1-Lipschitz signed value (negative inside) exact on its wall.

use nalgebra::{Point3, Vector3};

use super::section::{End, Section};
use super::spec::{ChamberShape, ChamberSpec};

/// One straight piece of a passage's centre line with its section. Between two segments of
/// one passage the ends are [`End::Round`], so a bend in plan view is filled exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    a: Point3<f64>,
    tangent: Vector3<f64>,
    left: Vector3<f64>,
    up: Vector3<f64>,
    length_m: f64,
    section: Section,
    before: End,
    after: End,
}

impl Segment {
    /// The segment from `a` to `b` (distinct, not steeper than the axis allows).
    pub fn new(a: Point3<f64>, b: Point3<f64>, section: Section, ends: [End; 2]) -> Segment {
        let d = b - a;
        let tangent = d.normalize();
        let left = Vector3::z().cross(&tangent).normalize();
        Segment {
            a,
            tangent,
            left,
            up: tangent.cross(&left),
            length_m: d.norm(),
            section,
            before: ends[0],
            after: ends[1],
        }
    }

    /// Signed value at `p`, m.
    pub fn value(&self, p: &Point3<f64>) -> f64 {
        let d = p - self.a;
        let u = d.dot(&self.tangent);
        let v = d.dot(&self.left).abs();
        let w = d.dot(&self.up);
        let (before, after) = (-u, u - self.length_m);
        let (past, end) = if before > 0.0 {
            (before, self.before)
        } else {
            (after, self.after)
        };
        let lateral = if end == End::Round && past > 0.0 {
            past.hypot(v)
        } else {
            v
        };
        let mut value = self.section.value(lateral, w);
        // A cap bounds the inside too: the field stays continuous across it.
        if self.before == End::Flat {
            value = value.max(before);
        }
        if self.after == End::Flat {
            value = value.max(after);
        }
        value
    }

    /// The end points, m.
    pub fn ends(&self) -> [Point3<f64>; 2] {
        [self.a, self.a + self.tangent * self.length_m]
    }

    /// Whether either end is open (the segment reaches the edge of the meshed region).
    pub fn is_open(&self) -> bool {
        self.before == End::Open || self.after == End::Open
    }

    /// Largest distance from the centre line to the wall, m.
    pub fn reach_m(&self) -> f64 {
        self.section.reach_m()
    }
}

/// A chamber placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Chamber {
    centre: Point3<f64>,
    cos_yaw: f64,
    sin_yaw: f64,
    shape: ChamberShape,
}

impl Chamber {
    /// The chamber of `spec`.
    pub fn new(spec: &ChamberSpec) -> Chamber {
        Chamber {
            centre: spec.centre,
            cos_yaw: spec.yaw_rad.cos(),
            sin_yaw: spec.yaw_rad.sin(),
            shape: spec.shape,
        }
    }

    /// Signed value at `p`, m.
    pub fn value(&self, p: &Point3<f64>) -> f64 {
        let d = p - self.centre;
        let q = [
            self.cos_yaw * d.x + self.sin_yaw * d.y,
            -self.sin_yaw * d.x + self.cos_yaw * d.y,
            d.z,
        ];
        match self.shape {
            ChamberShape::RoundedBox {
                half_extents_m: h,
                corner_radius_m: r,
            } => {
                let e: [f64; 3] = std::array::from_fn(|k| q[k].abs() - (h[k] - r));
                let outside = e.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
                let inside = e[0].max(e[1]).max(e[2]).min(0.0);
                outside + inside - r
            }
            ChamberShape::Ellipsoid { semi_axes_m: s } => {
                let k = (0..3).map(|i| (q[i] / s[i]).powi(2)).sum::<f64>().sqrt();
                (k - 1.0) * s[0].min(s[1]).min(s[2])
            }
        }
    }

    /// Bounding box `(lo, hi)`, m.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let h = match self.shape {
            ChamberShape::RoundedBox { half_extents_m, .. } => half_extents_m,
            ChamberShape::Ellipsoid { semi_axes_m } => semi_axes_m,
        };
        let (c, s) = (self.cos_yaw.abs(), self.sin_yaw.abs());
        let ext = [c * h[0] + s * h[1], s * h[0] + c * h[1], h[2]];
        let p = self.centre;
        (
            [p.x - ext[0], p.y - ext[1], p.z - ext[2]],
            [p.x + ext[0], p.y + ext[1], p.z + ext[2]],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(ends: [End; 2]) -> Segment {
        let s = Section::circular(2.0);
        Segment::new(Point3::origin(), Point3::new(10.0, 0.0, 0.0), s, ends)
    }

    #[test]
    fn ends_open_cap_or_round_off() {
        let p = Point3::new(12.0, 0.0, 0.0);
        assert!((seg([End::Flat, End::Open]).value(&p) + 2.0).abs() < 1e-12);
        assert!((seg([End::Flat, End::Flat]).value(&p) - 2.0).abs() < 1e-12);
        assert!(seg([End::Flat, End::Round]).value(&p).abs() < 1e-12);
        let behind = Point3::new(-1.0, 0.0, 0.0);
        assert!((seg([End::Flat, End::Open]).value(&behind) - 1.0).abs() < 1e-12);
        // Inside, near a cap, the value is the distance to the cap.
        let near = Point3::new(9.5, 0.0, 0.0);
        assert!((seg([End::Flat, End::Flat]).value(&near) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn chambers_are_exact_on_their_faces() {
        let spec = ChamberSpec {
            name: "c".into(),
            centre: Point3::new(5.0, 0.0, 1.0),
            yaw_rad: std::f64::consts::FRAC_PI_2,
            shape: ChamberShape::RoundedBox {
                half_extents_m: [8.0, 5.0, 3.0],
                corner_radius_m: 1.0,
            },
        };
        let c = Chamber::new(&spec);
        // Yawed 90°: the 8 m half-length lies along y.
        assert!(c.value(&Point3::new(5.0, 8.0, 1.0)).abs() < 1e-12);
        assert!(c.value(&Point3::new(10.0, 0.0, 1.0)).abs() < 1e-12);
        assert!((c.value(&Point3::new(5.0, 0.0, 1.0)) + 3.0).abs() < 1e-12);
        let (lo, hi) = c.bounds();
        assert!((lo[1] + 8.0).abs() < 1e-9 && (hi[0] - 10.0).abs() < 1e-9);
    }
}
