//! A route through a network: the centre line of the passages it takes as an [`Axis`],
//! rounded through each junction by a circular fillet (so the tangent, and the ψd truth, is
//! continuous), with the arc lengths of the junctions along it.

use nalgebra::{Point3, Vector3};

use super::NetworkError;
use crate::tunnel::{Axis, spline};

/// Spacing of the route axis's samples, m.
pub const ROUTE_STEP_M: f64 = 0.1;
/// Where a route's flight starts, m along its axis (past a capped entry).
pub const START_S_M: f64 = 5.0;
/// How far before an open exit a route's flight ends, m.
pub const END_MARGIN_M: f64 = 5.0;

/// Which way a route leaves a junction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RouteKind {
    /// On along the main passage.
    Straight,
    /// Into the branch on the left.
    Left,
    /// Into the branch on the right.
    Right,
}

impl RouteKind {
    /// All kinds, in the order presets list them.
    pub const ALL: [RouteKind; 3] = [RouteKind::Straight, RouteKind::Left, RouteKind::Right];

    /// `straight`, `left` or `right`.
    pub fn name(self) -> &'static str {
        match self {
            RouteKind::Straight => "straight",
            RouteKind::Left => "left",
            RouteKind::Right => "right",
        }
    }

    /// Parses [`RouteKind::name`].
    pub fn by_name(name: &str) -> Option<RouteKind> {
        RouteKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// What a route passes at a junction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JunctionKind {
    /// Passages meet (a fork, crossing or side gallery's mouth).
    Branch,
    /// The route enters or leaves a chamber (the mouth in its wall).
    ChamberMouth,
    /// A dead-end pocket opens off the route.
    Pocket,
}

/// A junction along a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Junction {
    /// Arc length along the route's axis of the point nearest the junction, m.
    pub s_m: f64,
    /// What is there.
    pub kind: JunctionKind,
}

/// How to draw a route: its waypoints on the passages' centre lines and its junctions.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteSpec {
    /// Which route this is.
    pub kind: RouteKind,
    /// Waypoints in flight order, m (the route runs straight between them).
    pub waypoints: Vec<Point3<f64>>,
    /// Radius of the fillets at the waypoints, m (shortened where a leg is short).
    pub fillet_m: f64,
    /// Nominal wall distance along the route, m (the axis's radius column).
    pub radius_m: f64,
    /// The junctions (world points) the route passes.
    pub junctions: Vec<(Point3<f64>, JunctionKind)>,
    /// The route ends at a wall (a dead end) rather than an open exit.
    pub ends_capped: bool,
}

/// A route ready to fly: its axis, junctions and the flight's start and end.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Which route this is.
    pub kind: RouteKind,
    /// The centre line, from the entry to the exit.
    pub axis: Axis,
    /// Junctions in order of arc length.
    pub junctions: Vec<Junction>,
    /// Where the flight starts, m along the axis.
    pub start_s_m: f64,
    /// Where it ends, m along the axis (the exit less a margin; the cap of a dead end).
    pub end_s_m: f64,
    /// Arc length of the wall closing the route, for a dead end, m.
    pub dead_end_s_m: Option<f64>,
}

impl Route {
    /// Builds the route of `spec`.
    pub fn new(spec: &RouteSpec) -> Result<Route, NetworkError> {
        let dense = filleted(&spec.waypoints, spec.fillet_m);
        let tagged: Vec<_> = dense.iter().map(|p| (*p, spec.radius_m)).collect();
        let samples = spline::resample(&tagged, false, ROUTE_STEP_M);
        let points: Vec<_> = samples.iter().map(|s| s.0).collect();
        let radii: Vec<_> = samples.iter().map(|s| s.1).collect();
        let axis = Axis::from_points(&points, Some(&radii), false)?;
        let mut junctions: Vec<Junction> = spec
            .junctions
            .iter()
            .map(|(p, kind)| Junction {
                s_m: axis.nearest(p).s_m,
                kind: *kind,
            })
            .collect();
        junctions.sort_by(|a, b| a.s_m.total_cmp(&b.s_m));
        let length = axis.length_m();
        let (end_s_m, dead_end_s_m) = if spec.ends_capped {
            (length, Some(length))
        } else {
            (length - END_MARGIN_M, None)
        };
        Ok(Route {
            kind: spec.kind,
            axis,
            junctions,
            start_s_m: START_S_M,
            end_s_m,
            dead_end_s_m,
        })
    }

    /// Distance to fly from the start to the end, m.
    pub fn distance_m(&self) -> f64 {
        self.end_s_m - self.start_s_m
    }

    /// The start pose as `x, y, z, yaw_rad` (for `tunnel fly --start`).
    pub fn start_xyz_yaw(&self) -> [f64; 4] {
        let a = self.axis.at(self.start_s_m);
        let p = a.position;
        [p.x, p.y, p.z, a.tangent.y.atan2(a.tangent.x)]
    }
}

/// The polyline through `points` with each corner replaced by a circular arc of radius
/// `fillet_m` tangent to both legs (shortened so that an arc takes at most 45 % of a leg),
/// sampled every [`ROUTE_STEP_M`] on the arcs.
pub fn filleted(points: &[Point3<f64>], fillet_m: f64) -> Vec<Point3<f64>> {
    let mut out = Vec::with_capacity(points.len() * 8);
    if let Some(first) = points.first() {
        out.push(*first);
    }
    for i in 1..points.len().saturating_sub(1) {
        let (a, p, b) = (points[i - 1], points[i], points[i + 1]);
        let (d1, d2) = ((p - a).normalize(), (b - p).normalize());
        let turn = d1.dot(&d2).clamp(-1.0, 1.0).acos();
        if turn < 1e-6 {
            out.push(p);
            continue;
        }
        let half = (0.5 * turn).tan();
        let t = (fillet_m * half).min(0.45 * (p - a).norm().min((b - p).norm()));
        arc(&mut out, p - d1 * t, d1, d2, t / half, turn);
    }
    if points.len() > 1 {
        out.push(points[points.len() - 1]);
    }
    out
}

/// Appends the arc that leaves `start` along `d1` and turns by `turn` (rad) toward `d2`.
fn arc(
    out: &mut Vec<Point3<f64>>,
    start: Point3<f64>,
    d1: Vector3<f64>,
    d2: Vector3<f64>,
    rho: f64,
    turn: f64,
) {
    let n = (d2 - d1 * d1.dot(&d2)).normalize();
    let centre = start + n * rho;
    let steps = ((rho * turn / ROUTE_STEP_M).ceil() as usize).max(1);
    for k in 0..=steps {
        let phi = turn * k as f64 / steps as f64;
        out.push(centre + (-n * phi.cos() + d1 * phi.sin()) * rho);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fillet_keeps_the_heading_continuous() {
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(50.0, 0.0, 0.0),
            Point3::new(50.0, 50.0, 0.0),
        ];
        let spec = RouteSpec {
            kind: RouteKind::Left,
            waypoints: pts.to_vec(),
            fillet_m: 4.0,
            radius_m: 2.0,
            junctions: vec![(pts[1], JunctionKind::Branch)],
            ends_capped: false,
        };
        let route = Route::new(&spec).unwrap();
        let s = route.axis.samples();
        let worst = s
            .windows(2)
            .map(|w| w[0].tangent.angle(&w[1].tangent))
            .fold(0.0, f64::max);
        // A 4 m arc sampled every 0.1 m turns 1.4° a sample (central differences: less).
        assert!(worst < 0.03, "heading jumps by {worst} rad");
        // 100 m of legs less the corner cut: 2·4 − 2π·4/4.
        let expected = 100.0 - 8.0 + std::f64::consts::TAU;
        assert!((route.axis.length_m() - expected).abs() < 0.05);
        let j = route.junctions[0].s_m;
        assert!((j - expected / 2.0).abs() < 0.1, "junction at {j}");
        assert!((route.distance_m() - (route.axis.length_m() - 10.0)).abs() < 1e-9);
    }

    #[test]
    fn route_names_round_trip() {
        for k in RouteKind::ALL {
            assert_eq!(RouteKind::by_name(k.name()), Some(k));
        }
        assert_eq!(RouteKind::by_name("up"), None);
    }
}
