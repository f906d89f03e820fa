//! Sweeps the cross-section along the axis into a triangle mesh.

use nalgebra::Vector3;

use super::axis::{Axis, left_unit};
use super::roughness::WallNoise;
use super::spec::{SectionShape, TunnelSpec};
use crate::mesh::Mesh;

/// Smallest wall distance the roughness may leave, as a fraction of the local radius.
const MIN_WALL_FRACTION: f64 = 0.2;

/// Distance from the axis to the undisturbed wall in direction θ of the section plane
/// (θ = 0 left, π/2 up), m.
fn section_radius(section: &SectionShape, radius_m: f64, theta: f64) -> f64 {
    match *section {
        SectionShape::Circular => radius_m,
        SectionShape::Horseshoe { floor_depth_m } => {
            let down = -theta.sin();
            if down * radius_m > floor_depth_m {
                floor_depth_m / down
            } else {
                radius_m
            }
        }
    }
}

/// The mesh of `spec` around `axis`: rings of `spec.segments` vertices every
/// `spec.ring_step_m`, triangles wound with normals into the tunnel, and (if `cap_ends` and
/// the axis is open) fan caps at both ends.
pub fn sweep(spec: &TunnelSpec, axis: &Axis) -> Mesh {
    let noise = WallNoise::new(spec.seed, spec.radius_m);
    let length = axis.length_m();
    let closed = axis.is_closed();
    let rings = if closed {
        (length / spec.ring_step_m).round().max(3.0) as usize
    } else {
        (length / spec.ring_step_m).ceil().max(1.0) as usize + 1
    };
    let ds = if closed {
        length / rings as f64
    } else {
        length / (rings - 1) as f64
    };
    let m = spec.segments;
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(rings * m + 2),
        triangles: Vec::with_capacity(2 * rings * m + 2 * m),
    };
    let mut centres = Vec::with_capacity(2);
    // parry3d's ray-triangle test is not watertight: a ray meeting a shared edge exactly can
    // slip between two triangles. Were the vertices of a ring coplanar, every beam lying in
    // that plane (a level beam across the tunnel from a pose placed on a ring) would meet an
    // edge. So odd and even vertices sit a quarter ring step before and after the ring
    // (their edges cross its plane at single points), and the angles start a quarter step
    // off, so those points are never straight left, right, up or down of the axis.
    let stagger = 0.25 * ds;
    for k in 0..rings {
        let centre = axis.at(k as f64 * ds);
        let radius = centre.radius_m.unwrap_or(spec.radius_m);
        for j in 0..m {
            let shift = if j % 2 == 0 { -stagger } else { stagger };
            let a = axis.at(k as f64 * ds + shift);
            let left = left_unit(&a.tangent);
            let up = a.tangent.cross(&left);
            let theta = (j as f64 + 0.25) / m as f64 * std::f64::consts::TAU;
            let dir: Vector3<f64> = left * theta.cos() + up * theta.sin();
            let r0 = section_radius(&spec.section, radius, theta);
            let base = a.position + dir * r0;
            let bump = spec.roughness * radius * noise.at([base.x, base.y, base.z]);
            let r = (r0 + bump).max(MIN_WALL_FRACTION * r0);
            let p = a.position + dir * r;
            mesh.vertices.push([p.x, p.y, p.z]);
        }
        if k == 0 || k == rings - 1 {
            centres.push(centre.position);
        }
    }
    let idx = |k: usize, j: usize| ((k % rings) * m + j % m) as u32;
    let quads = if closed { rings } else { rings - 1 };
    for k in 0..quads {
        for j in 0..m {
            let (a, b, c, d) = (idx(k, j), idx(k + 1, j), idx(k, j + 1), idx(k + 1, j + 1));
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([c, b, d]);
        }
    }
    if spec.cap_ends && !closed {
        for (end, c) in centres.iter().enumerate() {
            let ci = mesh.vertices.len() as u32;
            mesh.vertices.push([c.x, c.y, c.z]);
            let k = if end == 0 { 0 } else { rings - 1 };
            for j in 0..m {
                let (p, q) = (idx(k, j), idx(k, j + 1));
                mesh.triangles
                    .push(if end == 0 { [ci, p, q] } else { [ci, q, p] });
            }
        }
    }
    mesh
}
