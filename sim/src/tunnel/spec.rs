//! What to generate: shape, radius, section, roughness, seed, length and mesh resolution.

use super::nodes::NodeList;

/// The path of the axis.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A straight tunnel along +x.
    Straight,
    /// One bend of `turn_deg` between two straight stretches.
    Curve,
    /// Two opposite bends.
    S,
    /// Four alternating bends (the paper's double-S).
    DoubleS,
    /// Six alternating bends (the paper's triple-S).
    TripleS,
    /// A closed figure-eight circuit for laps. The axis is a lemniscate of Gerono in plan
    /// view; its height follows `z = (h/2)·cos u` along the curve parameter `u`, so the two
    /// passes through the crossing are `h` apart vertically (an over/under bridge, the tubes
    /// never meet): `h = max(3.5·R, 2·R·(1 + roughness) + 1 m)`. Between the crossing passes
    /// each lobe is a smooth ramp.
    Eight,
    /// Grown from the seed with bounded curvature (turn radius ≥ max(4·R, 10 m)), heading
    /// kept within ±80° of +x (so it cannot loop back on itself) and gentle slopes (≤ 8 %).
    Random,
    /// Through user-given nodes (see [`NodeList`]).
    Nodes(NodeList),
}

impl Shape {
    /// Parses a shape name (`straight`, `curve`, `s`, `double-s`, `triple-s`, `eight`,
    /// `random`); node lists come from [`NodeList::read`].
    pub fn by_name(name: &str) -> Option<Shape> {
        Some(match name {
            "straight" => Shape::Straight,
            "curve" => Shape::Curve,
            "s" => Shape::S,
            "double-s" => Shape::DoubleS,
            "triple-s" => Shape::TripleS,
            "eight" => Shape::Eight,
            "random" => Shape::Random,
            _ => return None,
        })
    }

    /// The shape's name (`nodes` for a node list).
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Straight => "straight",
            Shape::Curve => "curve",
            Shape::S => "s",
            Shape::DoubleS => "double-s",
            Shape::TripleS => "triple-s",
            Shape::Eight => "eight",
            Shape::Random => "random",
            Shape::Nodes(_) => "nodes",
        }
    }

    /// The names accepted by [`Shape::by_name`].
    pub const NAMES: [&'static str; 7] = [
        "straight", "curve", "s", "double-s", "triple-s", "eight", "random",
    ];

    /// Default axis length for the shape, m (one lap for `eight`).
    pub fn default_length_m(&self) -> f64 {
        match self {
            Shape::Straight => 60.0,
            Shape::Curve => 80.0,
            Shape::S => 120.0,
            Shape::DoubleS => 160.0,
            Shape::TripleS => 260.0,
            Shape::Eight => 100.0,
            Shape::Random => 200.0,
            Shape::Nodes(_) => 0.0,
        }
    }
}

/// The cross-section of the tunnel around its axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SectionShape {
    /// A circle of the tunnel radius.
    Circular,
    /// The circle cut by a flat floor `floor_depth_m` below the axis (0 < depth ≤ radius).
    Horseshoe {
        /// Distance from the axis down to the floor, m.
        floor_depth_m: f64,
    },
}

/// Everything [`generate`](super::generate) needs; equal specs give bit-identical tunnels.
#[derive(Debug, Clone, PartialEq)]
pub struct TunnelSpec {
    /// Path of the axis.
    pub shape: Shape,
    /// Nominal wall radius, m (node lists may override it per node).
    pub radius_m: f64,
    /// Cross-section.
    pub section: SectionShape,
    /// Peak radial wall displacement as a fraction of the radius (0 = smooth, paper range
    /// 0–0.4, at most 0.5). The noise is smooth and 3D, with blobs of about 1.5·R and bumps
    /// of about 0.5·R, so strong roughness pinches the section into narrow spots.
    pub roughness: f64,
    /// Seed of the roughness noise and of the `random` shape.
    pub seed: u64,
    /// Axis length, m (ignored for node lists; one lap for `eight`).
    pub length_m: f64,
    /// Heading change of each bend of `curve`, `s`, `double-s`, `triple-s`, degrees.
    pub turn_deg: f64,
    /// Spacing of the axis samples, m.
    pub axis_step_m: f64,
    /// Spacing of the mesh's vertex rings along the axis, m.
    pub ring_step_m: f64,
    /// Vertices per ring.
    pub segments: usize,
    /// Close the two ends of an open tunnel with flat caps (a dead end the LiDARs see);
    /// otherwise rays leaving through an end are no-returns.
    pub cap_ends: bool,
}

impl TunnelSpec {
    /// A smooth circular tunnel of `shape` with radius 2 m, the shape's default length,
    /// 90° bends, axis samples every 0.1 m, rings every 0.25 m of 48 vertices, capped ends.
    pub fn new(shape: Shape) -> TunnelSpec {
        let length_m = shape.default_length_m();
        TunnelSpec {
            shape,
            radius_m: 2.0,
            section: SectionShape::Circular,
            roughness: 0.0,
            seed: 0,
            length_m,
            turn_deg: 90.0,
            axis_step_m: 0.1,
            ring_step_m: 0.25,
            segments: 48,
            cap_ends: true,
        }
    }
}
