//! Named networks for the hard cases, each with its routes: junctions (T, Y, crossing),
//! side galleries at 45° and 90°, a chamber with a dead-end pocket, a dead end.
//!
//! All passages are circular, r = 2 m, level, with 50 m before and after each junction;
//! the entry is capped 5 m behind the start, every exit other than a dead end is open.

use super::NetworkError;
use super::layout::{Layout, Pocket, chamber, dead_end, fork, main_line};
use super::route::{Route, RouteKind, RouteSpec};
use super::section::Section;
use super::spec::NetworkSpec;

/// Radius of the presets' passages, m (the paper's scenarios).
pub const PRESET_RADIUS_M: f64 = 2.0;
/// Length of each arm before and after a junction, m.
pub const ARM_M: f64 = 50.0;
/// The presets' layout: circular passages of [`PRESET_RADIUS_M`], arms of [`ARM_M`].
pub const PRESET_LAYOUT: Layout = Layout {
    section: Section::Circular {
        radius_m: PRESET_RADIUS_M,
    },
    arm_m: ARM_M,
};

/// Half the length, width and height of the presets' chamber, m.
pub const CHAMBER_HALF_M: [f64; 3] = [8.0, 5.0, 3.0];
/// Distance from the dead end's capped entry to its cap, m.
pub const DEAD_END_M: f64 = 60.0;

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

impl Preset {
    /// The preset called `name`.
    pub fn by_name(name: &str) -> Result<Preset, NetworkError> {
        use RouteKind::{Left, Right};
        let l = PRESET_LAYOUT;
        let (description, (spec, routes)) = match name {
            "t" => (
                "T junction: the stem ends in a cross passage, branches left and right",
                fork(&l, &[(90.0, Left), (-90.0, Right)]),
            ),
            "y" => (
                "Y fork: branches at ±30°",
                fork(&l, &[(30.0, Left), (-30.0, Right)]),
            ),
            "x" => (
                "crossing: straight on, or turn left or right",
                main_line(&l, &[(90.0, Left), (-90.0, Right)], Some((-90.0, 90.0))),
            ),
            "gallery-45" => (
                "straight main tunnel, a side gallery leaves to the left at 45°",
                main_line(&l, &[(45.0, Left)], None),
            ),
            "gallery-90" => (
                "straight main tunnel, a side gallery leaves to the left at 90°",
                main_line(&l, &[(90.0, Left)], None),
            ),
            "chamber" => (
                "chamber on the route with a 15 m dead-end pocket leaving it sideways (left)",
                chamber(&l, CHAMBER_HALF_M, Pocket::Side { left: true }),
            ),
            "chamber-ahead" => (
                "chamber on the route with a 15 m dead-end pocket leaving its far wall 30° left of ahead",
                chamber(&l, CHAMBER_HALF_M, Pocket::Ahead { deg: 30.0 }),
            ),
            "dead-end" => (
                "straight tunnel capped 60 m from its capped entry",
                dead_end(&l, DEAD_END_M),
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
