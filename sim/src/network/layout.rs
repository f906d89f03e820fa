//! The hard cases' layouts at any size: a fork, a main passage with side galleries or a
//! crossing, a chamber with a dead-end pocket, a dead end. The [`Preset`](super::Preset)s
//! are these at [`PRESET_LAYOUT`](super::PRESET_LAYOUT); the CNN's training set draws their sizes and angles at
//! random.
//!
//! ```
//! use tunnel_sim::network::{Layout, RouteKind, Route, Section, fork};
//! let layout = Layout { section: Section::circular(3.0), arm_m: 30.0 };
//! let (spec, routes) = fork(&layout, &[(60.0, RouteKind::Left), (-45.0, RouteKind::Right)]);
//! assert_eq!(spec.passages.len(), 3);
//! let left = Route::new(&routes[0]).unwrap();
//! assert!((left.junctions[0].s_m - 30.0).abs() < 3.0);
//! ```

use nalgebra::{Point3, Vector3};

use super::route::{JunctionKind, RouteKind, RouteSpec};
use super::section::{End, Section};
use super::spec::{ChamberShape, ChamberSpec, NetworkSpec, PassageSpec};

/// Length of a chamber's dead-end pocket beyond the chamber wall, m.
pub const POCKET_M: f64 = 15.0;

/// The size of a layout: every passage's section and the length of each arm before and
/// after its junction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Section of every passage.
    pub section: Section,
    /// Length of each arm before and after the junction, m.
    pub arm_m: f64,
}

impl Layout {
    /// The passages' nominal wall distance (the section's smallest half-extent), m: the
    /// routes' fillet and radius column.
    pub fn radius_m(&self) -> f64 {
        self.section.min_half_extent_m()
    }

    fn passage(&self, name: &str, nodes: &[Point3<f64>], ends: [End; 2]) -> PassageSpec {
        PassageSpec::straight(name, nodes, self.section, ends)
    }

    fn route(
        &self,
        kind: RouteKind,
        waypoints: &[Point3<f64>],
        junctions: &[(Point3<f64>, JunctionKind)],
    ) -> RouteSpec {
        RouteSpec {
            kind,
            waypoints: waypoints.to_vec(),
            fillet_m: self.radius_m(),
            radius_m: self.radius_m(),
            junctions: junctions.to_vec(),
            ends_capped: false,
        }
    }
}

/// Where a chamber's dead-end pocket leaves it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pocket {
    /// From the middle of a side wall, square to the route.
    Side {
        /// The left wall (else the right).
        left: bool,
    },
    /// From the far wall, `deg` from ahead (left positive), beside the exit.
    Ahead {
        /// Heading from ahead, degrees.
        deg: f64,
    },
}

fn pt(x: f64, y: f64) -> Point3<f64> {
    Point3::new(x, y, 0.0)
}

fn heading(deg: f64) -> Vector3<f64> {
    let a = deg.to_radians();
    Vector3::new(a.cos(), a.sin(), 0.0)
}

/// A stem along +x to the junction at x = `arm_m`, then one branch per heading (degrees,
/// left positive), with the route kind each branch is.
pub fn fork(layout: &Layout, branches: &[(f64, RouteKind)]) -> (NetworkSpec, Vec<RouteSpec>) {
    let (entry, j) = (pt(0.0, 0.0), pt(layout.arm_m, 0.0));
    let mut passages = vec![layout.passage("stem", &[entry, j], [End::Flat, End::Round])];
    let mut routes = Vec::new();
    for &(deg, kind) in branches {
        let exit = j + heading(deg) * layout.arm_m;
        passages.push(layout.passage(kind.name(), &[j, exit], [End::Round, End::Open]));
        routes.push(layout.route(kind, &[entry, j, exit], &[(j, JunctionKind::Branch)]));
    }
    (NetworkSpec::new(passages, vec![]), routes)
}

/// A main passage along +x through the junction at x = `arm_m`, and side passages leaving
/// it at `sides` (heading in degrees, route kind). `cross` (the headings of its two ends,
/// degrees) makes one passage cross the main one instead (an X), which the sides' routes
/// take.
pub fn main_line(
    layout: &Layout,
    sides: &[(f64, RouteKind)],
    cross: Option<(f64, f64)>,
) -> (NetworkSpec, Vec<RouteSpec>) {
    let arm = layout.arm_m;
    let (entry, j, exit) = (pt(0.0, 0.0), pt(arm, 0.0), pt(2.0 * arm, 0.0));
    let mut passages = vec![layout.passage("main", &[entry, exit], [End::Flat, End::Open])];
    let mut routes = vec![layout.route(
        RouteKind::Straight,
        &[entry, exit],
        &[(j, JunctionKind::Branch)],
    )];
    for &(deg, kind) in sides {
        let far = j + heading(deg) * arm;
        if cross.is_none() {
            passages.push(layout.passage(kind.name(), &[j, far], [End::Round, End::Open]));
        }
        routes.push(layout.route(kind, &[entry, j, far], &[(j, JunctionKind::Branch)]));
    }
    if let Some((a_deg, b_deg)) = cross {
        let (a, b) = (j + heading(a_deg) * arm, j + heading(b_deg) * arm);
        passages.push(layout.passage("cross", &[a, b], [End::Open, End::Open]));
    }
    (NetworkSpec::new(passages, vec![]), routes)
}

/// A straight route through a rounded-box chamber of half-extents `half_m` (length, width,
/// height; its floor level with the passages' floor) entered `arm_m` from the entry, with a
/// capped [`POCKET_M`] pocket leaving it.
pub fn chamber(layout: &Layout, half_m: [f64; 3], pocket: Pocket) -> (NetworkSpec, Vec<RouteSpec>) {
    let (arm, r) = (layout.arm_m, layout.radius_m());
    let centre = Point3::new(
        arm + half_m[0],
        0.0,
        half_m[2] - layout.section.floor_depth_m(),
    );
    let (entry, exit) = (pt(0.0, 0.0), pt(2.0 * arm + 2.0 * half_m[0], 0.0));
    let (wall_in, wall_out) = (pt(arm, 0.0), pt(arm + 2.0 * half_m[0], 0.0));
    let (pocket_start, pocket_deg, mouth) = match pocket {
        Pocket::Side { left } => {
            let sign = if left { 1.0 } else { -1.0 };
            let x = centre.x;
            (pt(x, sign * r), sign * 90.0, pt(x, sign * half_m[1]))
        }
        Pocket::Ahead { deg } => {
            let y = deg.signum() * r;
            let back = 1.5 * r;
            let mouth = pt(wall_out.x, y + back * deg.to_radians().tan());
            (pt(wall_out.x - back, y), deg, mouth)
        }
    };
    let pocket_len = (mouth - pocket_start).norm() + POCKET_M;
    let pocket_end = pocket_start + heading(pocket_deg) * pocket_len;
    let into = heading(0.0) * (2.0 * r);
    let passages = vec![
        layout.passage("entry", &[entry, wall_in + into], [End::Flat, End::Round]),
        layout.passage("exit", &[wall_out - into, exit], [End::Round, End::Open]),
        layout.passage(
            "pocket",
            &[pocket_start, pocket_end],
            [End::Round, End::Flat],
        ),
    ];
    let chamber = ChamberSpec {
        name: "chamber".into(),
        centre,
        yaw_rad: 0.0,
        shape: ChamberShape::RoundedBox {
            half_extents_m: half_m,
            corner_radius_m: (0.75 * r).min(half_m[0]).min(half_m[1]).min(half_m[2]),
        },
    };
    let marks = [
        (wall_in, JunctionKind::ChamberMouth),
        (mouth, JunctionKind::Pocket),
        (wall_out, JunctionKind::ChamberMouth),
    ];
    let routes = vec![layout.route(RouteKind::Straight, &[entry, exit], &marks)];
    (NetworkSpec::new(passages, vec![chamber]), routes)
}

/// A straight passage capped at both ends, `length_m` long; its route ends at the cap.
pub fn dead_end(layout: &Layout, length_m: f64) -> (NetworkSpec, Vec<RouteSpec>) {
    let (entry, cap) = (pt(0.0, 0.0), pt(length_m, 0.0));
    let passages = vec![layout.passage("dead-end", &[entry, cap], [End::Flat, End::Flat])];
    let mut r = layout.route(RouteKind::Straight, &[entry, cap], &[]);
    r.ends_capped = true;
    (NetworkSpec::new(passages, vec![]), vec![r])
}
