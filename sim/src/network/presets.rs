//! Named networks for the hard cases, each with its routes: junctions (T, Y, crossing),
//! side galleries at 45° and 90°, a chamber with a dead-end pocket, a dead end.
//!
//! All passages are circular, r = 2 m, level, with 50 m before and after each junction;
//! the entry is capped 5 m behind the start, every exit other than a dead end is open.

use nalgebra::{Point3, Vector3};

use super::NetworkError;
use super::route::{JunctionKind, Route, RouteKind, RouteSpec};
use super::section::{End, Section};
use super::spec::{ChamberShape, ChamberSpec, NetworkSpec, PassageSpec};

/// Radius of the presets' passages, m (the paper's scenarios).
pub const PRESET_RADIUS_M: f64 = 2.0;
/// Length of each arm before and after a junction, m.
pub const ARM_M: f64 = 50.0;
/// Length of the chamber's dead-end pocket beyond the chamber wall, m.
pub const POCKET_M: f64 = 15.0;

/// The presets' names.
pub const PRESET_NAMES: [&str; 8] = [
    "t",
    "y",
    "x",
    "gallery-45",
    "gallery-90",
    "chamber",
    "chamber-ahead",
    "dead-end",
];

/// A named network and its routes.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// The name (one of [`PRESET_NAMES`]).
    pub name: &'static str,
    /// One line about it.
    pub description: &'static str,
    /// The network.
    pub spec: NetworkSpec,
    /// Its routes (straight first where there is one).
    pub routes: Vec<RouteSpec>,
}

fn pt(x: f64, y: f64) -> Point3<f64> {
    Point3::new(x, y, 0.0)
}

fn heading(deg: f64) -> Vector3<f64> {
    let a = deg.to_radians();
    Vector3::new(a.cos(), a.sin(), 0.0)
}

fn passage(name: &str, nodes: &[Point3<f64>], ends: [End; 2]) -> PassageSpec {
    PassageSpec::straight(name, nodes, Section::circular(PRESET_RADIUS_M), ends)
}

fn route(
    kind: RouteKind,
    waypoints: &[Point3<f64>],
    junctions: &[(Point3<f64>, JunctionKind)],
) -> RouteSpec {
    RouteSpec {
        kind,
        waypoints: waypoints.to_vec(),
        fillet_m: PRESET_RADIUS_M,
        radius_m: PRESET_RADIUS_M,
        junctions: junctions.to_vec(),
        ends_capped: false,
    }
}

/// A stem along +x to the junction at x = [`ARM_M`], then one branch per heading (degrees,
/// left positive), with the route kind each branch is.
fn fork(branches: &[(f64, RouteKind)]) -> (NetworkSpec, Vec<RouteSpec>) {
    let (entry, j) = (pt(0.0, 0.0), pt(ARM_M, 0.0));
    let mut passages = vec![passage("stem", &[entry, j], [End::Flat, End::Round])];
    let mut routes = Vec::new();
    for &(deg, kind) in branches {
        let exit = j + heading(deg) * ARM_M;
        passages.push(passage(kind.name(), &[j, exit], [End::Round, End::Open]));
        routes.push(route(kind, &[entry, j, exit], &[(j, JunctionKind::Branch)]));
    }
    (NetworkSpec::new(passages, vec![]), routes)
}

/// A main passage along +x through the junction at x = [`ARM_M`], and side passages leaving
/// it at `sides` (heading in degrees, route kind). `through` makes each side passage cross
/// the main one (an X) instead of starting at it.
fn main_line(sides: &[(f64, RouteKind)], through: bool) -> (NetworkSpec, Vec<RouteSpec>) {
    let (entry, j, exit) = (pt(0.0, 0.0), pt(ARM_M, 0.0), pt(2.0 * ARM_M, 0.0));
    let mut passages = vec![passage("main", &[entry, exit], [End::Flat, End::Open])];
    let mut routes = vec![route(
        RouteKind::Straight,
        &[entry, exit],
        &[(j, JunctionKind::Branch)],
    )];
    for &(deg, kind) in sides {
        let far = j + heading(deg) * ARM_M;
        if !through {
            passages.push(passage(kind.name(), &[j, far], [End::Round, End::Open]));
        }
        routes.push(route(kind, &[entry, j, far], &[(j, JunctionKind::Branch)]));
    }
    if through {
        let (a, b) = (j + heading(-90.0) * ARM_M, j + heading(90.0) * ARM_M);
        passages.push(passage("cross", &[a, b], [End::Open, End::Open]));
    }
    (NetworkSpec::new(passages, vec![]), routes)
}

/// A straight route through a chamber (8 × 5 × 3 m half-extents, floor level with the
/// passages' floor) with a capped pocket leaving it, given by its first node inside the
/// chamber, its heading (degrees) and its mouth on the chamber wall.
fn chamber(
    pocket_start: Point3<f64>,
    pocket_deg: f64,
    mouth: Point3<f64>,
) -> (NetworkSpec, Vec<RouteSpec>) {
    let half = [8.0, 5.0, 3.0];
    let centre = Point3::new(ARM_M + half[0], 0.0, half[2] - PRESET_RADIUS_M);
    let (entry, exit) = (pt(0.0, 0.0), pt(2.0 * ARM_M + 2.0 * half[0], 0.0));
    let (wall_in, wall_out) = (pt(ARM_M, 0.0), pt(ARM_M + 2.0 * half[0], 0.0));
    let pocket_len = (mouth - pocket_start).norm() + POCKET_M;
    let pocket_end = pocket_start + heading(pocket_deg) * pocket_len;
    let passages = vec![
        passage(
            "entry",
            &[entry, wall_in + heading(0.0) * 4.0],
            [End::Flat, End::Round],
        ),
        passage(
            "exit",
            &[wall_out - heading(0.0) * 4.0, exit],
            [End::Round, End::Open],
        ),
        passage(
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
            half_extents_m: half,
            corner_radius_m: 1.5,
        },
    };
    let marks = [
        (wall_in, JunctionKind::ChamberMouth),
        (mouth, JunctionKind::Pocket),
        (wall_out, JunctionKind::ChamberMouth),
    ];
    let routes = vec![route(RouteKind::Straight, &[entry, exit], &marks)];
    (NetworkSpec::new(passages, vec![chamber]), routes)
}

fn dead_end() -> (NetworkSpec, Vec<RouteSpec>) {
    let (entry, cap) = (pt(0.0, 0.0), pt(60.0, 0.0));
    let passages = vec![passage("dead-end", &[entry, cap], [End::Flat, End::Flat])];
    let mut r = route(RouteKind::Straight, &[entry, cap], &[]);
    r.ends_capped = true;
    (NetworkSpec::new(passages, vec![]), vec![r])
}

impl Preset {
    /// The preset called `name`.
    pub fn by_name(name: &str) -> Result<Preset, NetworkError> {
        use RouteKind::{Left, Right};
        let side_x = ARM_M + 8.0;
        let (description, (spec, routes)) = match name {
            "t" => (
                "T junction: the stem ends in a cross passage, branches left and right",
                fork(&[(90.0, Left), (-90.0, Right)]),
            ),
            "y" => (
                "Y fork: branches at ±30°",
                fork(&[(30.0, Left), (-30.0, Right)]),
            ),
            "x" => (
                "crossing: straight on, or turn left or right",
                main_line(&[(90.0, Left), (-90.0, Right)], true),
            ),
            "gallery-45" => (
                "straight main tunnel, a side gallery leaves to the left at 45°",
                main_line(&[(45.0, Left)], false),
            ),
            "gallery-90" => (
                "straight main tunnel, a side gallery leaves to the left at 90°",
                main_line(&[(90.0, Left)], false),
            ),
            "chamber" => (
                "chamber on the route with a 15 m dead-end pocket leaving it sideways (left)",
                chamber(pt(side_x, 2.0), 90.0, pt(side_x, 5.0)),
            ),
            "chamber-ahead" => (
                "chamber on the route with a 15 m dead-end pocket leaving its far wall 30° left of ahead",
                chamber(
                    pt(ARM_M + 13.0, 2.0),
                    30.0,
                    pt(ARM_M + 16.0, 2.0 + 3.0 * 30f64.to_radians().tan()),
                ),
            ),
            "dead-end" => (
                "straight tunnel capped 60 m from its capped entry",
                dead_end(),
            ),
            _ => {
                return Err(NetworkError::UnknownPreset {
                    name: name.to_string(),
                    valid: PRESET_NAMES.join(", "),
                });
            }
        };
        let name = PRESET_NAMES
            .iter()
            .find(|n| **n == name)
            .copied()
            .unwrap_or("");
        Ok(Preset {
            name,
            description,
            spec,
            routes,
        })
    }

    /// The route kinds this preset has.
    pub fn route_kinds(&self) -> Vec<RouteKind> {
        self.routes.iter().map(|r| r.kind).collect()
    }

    /// `straight` where the preset has it, else its first route.
    pub fn default_route(&self) -> RouteKind {
        let kinds = self.route_kinds();
        if kinds.contains(&RouteKind::Straight) {
            RouteKind::Straight
        } else {
            kinds[0]
        }
    }

    /// The route `kind`, or an error naming the routes this preset has.
    pub fn route(&self, kind: RouteKind) -> Result<Route, NetworkError> {
        let spec = self.routes.iter().find(|r| r.kind == kind).ok_or_else(|| {
            let valid: Vec<_> = self.route_kinds().iter().map(|k| k.name()).collect();
            NetworkError::UnknownRoute {
                preset: self.name.to_string(),
                route: kind.name().to_string(),
                valid: valid.join(", "),
            }
        })?;
        Route::new(spec)
    }
}
