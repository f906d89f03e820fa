//! Procedural tunnels: a smooth axis through nodes (centripetal Catmull-Rom, resampled by
//! arc length), a circular or horseshoe section swept along it, and seeded 3D noise
//! displacing the wall. Deterministic: the same [`TunnelSpec`] gives a bit-identical mesh.
//!
//! ```
//! use tunnel_sim::tunnel::{generate, Shape, TunnelSpec};
//! let mut spec = TunnelSpec::new(Shape::S);
//! spec.length_m = 60.0;
//! spec.roughness = 0.1;
//! spec.seed = 7;
//! let tunnel = generate(&spec).unwrap();
//! assert!((tunnel.axis.length_m() - 60.0).abs() < 1.0);
//! assert!(!tunnel.mesh.triangles.is_empty());
//! ```

mod axis;
mod build;
mod nodes;
mod passage;
mod roughness;
mod shapes;
mod spec;
pub(crate) mod spline;

pub use axis::{Axis, AxisError, AxisQuery, AxisSample, left_unit, wrap_pi};
pub(crate) use nodes::parse_number_lines;
pub use nodes::{Node, NodeFileError, NodeList};
pub use passage::Passage;
pub use roughness::WallNoise;
pub use shapes::eight_crossing_height_m;
pub use spec::{SectionShape, Shape, TunnelSpec};

use crate::mesh::Mesh;

/// A generated tunnel: its wall mesh and its axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Tunnel {
    /// The wall, m, world frame; normals point into the tunnel.
    pub mesh: Mesh,
    /// The longitudinal axis.
    pub axis: Axis,
}

/// Why a tunnel could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// A parameter of the spec is out of range.
    #[error("invalid tunnel parameter {name} = {value}: expected {expected}")]
    InvalidParameter {
        /// The field of [`TunnelSpec`].
        name: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
    /// The axis could not be built from the nodes.
    #[error("tunnel axis: {0}")]
    Axis(#[from] AxisError),
    /// The axis bends more tightly than the walls allow (rings would fold over).
    #[error(
        "axis bends too tightly at s = {s_m:.1} m: radius of curvature {curvature_radius_m:.2} m < {min_m:.2} m"
    )]
    TooTight {
        /// Where, m.
        s_m: f64,
        /// Radius of curvature there, m.
        curvature_radius_m: f64,
        /// Smallest allowed, m (1.2 × the widest wall distance).
        min_m: f64,
    },
    /// Two stretches of the tunnel that are far apart along the axis come too close.
    #[error(
        "tunnel runs into itself: s = {s_a_m:.1} m and s = {s_b_m:.1} m are {distance_m:.2} m apart"
    )]
    SelfIntersecting {
        /// Arc length of one stretch, m.
        s_a_m: f64,
        /// Arc length of the other, m.
        s_b_m: f64,
        /// Distance between their axis points, m.
        distance_m: f64,
    },
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), GenerateError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(GenerateError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}

fn validate(spec: &TunnelSpec) -> Result<(), GenerateError> {
    check(
        "radius_m",
        spec.radius_m,
        spec.radius_m > 0.05 && spec.radius_m <= 100.0,
        "0.05 < r ≤ 100 m",
    )?;
    check(
        "roughness",
        spec.roughness,
        (0.0..=0.5).contains(&spec.roughness),
        "0 ≤ x ≤ 0.5",
    )?;
    if !matches!(spec.shape, spec::Shape::Nodes(_)) {
        check(
            "length_m",
            spec.length_m,
            spec.length_m >= 1.0 && spec.length_m <= 100_000.0,
            "1 ≤ L ≤ 100 km",
        )?;
    }
    check(
        "turn_deg",
        spec.turn_deg,
        spec.turn_deg.abs() <= 180.0,
        "|turn| ≤ 180°",
    )?;
    check(
        "axis_step_m",
        spec.axis_step_m,
        spec.axis_step_m >= 0.01 && spec.axis_step_m <= 5.0,
        "0.01 ≤ step ≤ 5 m",
    )?;
    check(
        "ring_step_m",
        spec.ring_step_m,
        spec.ring_step_m >= 0.01 && spec.ring_step_m <= 10.0,
        "0.01 ≤ step ≤ 10 m",
    )?;
    let segments = spec.segments as f64;
    check(
        "segments",
        segments,
        (8..=1024).contains(&spec.segments),
        "8 ≤ n ≤ 1024",
    )?;
    if let SectionShape::Horseshoe { floor_depth_m } = spec.section {
        check(
            "floor_depth_m",
            floor_depth_m,
            floor_depth_m > 0.1 * spec.radius_m && floor_depth_m <= spec.radius_m,
            "0.1·r < depth ≤ r",
        )?;
    }
    if let Shape::Nodes(list) = &spec.shape {
        for n in &list.nodes {
            if let Some(r) = n.radius_m {
                check("node radius", r, r > 0.05 && r <= 100.0, "0.05 < r ≤ 100 m")?;
            }
        }
    }
    Ok(())
}

/// Builds the axis of `spec` (spline through the shape's nodes, resampled every
/// `axis_step_m`), without the mesh.
pub fn generate_axis(spec: &TunnelSpec) -> Result<Axis, GenerateError> {
    validate(spec)?;
    let nodes = shapes::nodes(spec);
    if nodes.points.len() < 2 {
        return Err(AxisError::TooFewPoints(nodes.points.len()).into());
    }
    let dense = spline::dense(&nodes.points, &nodes.radii, nodes.closed);
    let samples = spline::resample(&dense, nodes.closed, spec.axis_step_m);
    let points: Vec<_> = samples.iter().map(|s| s.0).collect();
    let radii: Vec<_> = samples.iter().map(|s| s.1).collect();
    let axis = Axis::from_points(&points, Some(&radii), nodes.closed)?;
    check_geometry(spec, &axis)?;
    Ok(axis)
}

/// Rejects axes whose bends fold the walls over, or that come back onto themselves.
fn check_geometry(spec: &TunnelSpec, axis: &Axis) -> Result<(), GenerateError> {
    let samples = axis.samples();
    let reach = |r: Option<f64>| r.unwrap_or(spec.radius_m) * (1.0 + spec.roughness);
    let n = samples.len();
    // Curvature from tangents about one radius apart.
    let span = ((spec.radius_m / spec.axis_step_m).round() as usize).max(1);
    for i in 0..n {
        let j = if axis.is_closed() {
            (i + span) % n
        } else {
            (i + span).min(n - 1)
        };
        if j == i {
            continue;
        }
        let (a, b) = (&samples[i], &samples[j]);
        let ds = (b.position - a.position).norm();
        let dtheta = a.tangent.angle(&b.tangent);
        // Only full spans: over a sliver the tangents' difference is noise.
        if dtheta > 1e-9 && ds > 0.5 * span as f64 * spec.axis_step_m {
            let rho = ds / dtheta;
            let min = 1.2 * reach(a.radius_m);
            if rho < min {
                return Err(GenerateError::TooTight {
                    s_m: a.s_m,
                    curvature_radius_m: rho,
                    min_m: min,
                });
            }
        }
    }
    // Self-approach on a coarse subsample.
    let stride = ((1.0 / spec.axis_step_m).round() as usize).max(1);
    let coarse: Vec<_> = samples.iter().step_by(stride).collect();
    let len = axis.length_m();
    for (ia, a) in coarse.iter().enumerate() {
        for b in coarse.iter().skip(ia + 1) {
            let mut gap = b.s_m - a.s_m;
            if axis.is_closed() {
                gap = gap.min(len - gap);
            }
            let min = 1.1 * (reach(a.radius_m) + reach(b.radius_m));
            if gap > 3.0 * min {
                let d = (b.position - a.position).norm();
                if d < min {
                    return Err(GenerateError::SelfIntersecting {
                        s_a_m: a.s_m,
                        s_b_m: b.s_m,
                        distance_m: d,
                    });
                }
            }
        }
    }
    Ok(())
}

/// Generates the tunnel of `spec`: axis and wall mesh.
pub fn generate(spec: &TunnelSpec) -> Result<Tunnel, GenerateError> {
    let axis = generate_axis(spec)?;
    let mesh = build::sweep(spec, &axis);
    Ok(Tunnel { mesh, axis })
}
