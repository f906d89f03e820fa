//! A mesh far from its frame's origin (a georeferenced mine scan in UTM
//! coordinates, say) is flown in a frame shifted next to it: parry3d holds the
//! mesh and casts rays in f32, which 9 000 km from the origin resolves only 1 m.

use crate::flight_error::FlightError;
use nalgebra::{Point3, Vector3};
use tunnel_sim::mesh::Mesh;
use tunnel_sim::tunnel::Axis;

/// A mesh whose bounding box centre lies farther than this from the origin is
/// shifted, m (there f32 still resolves 1 mm).
pub const FAR_M: f64 = 1.0e4;

/// The shift that brings `mesh` next to the origin (its bounding box centre,
/// rounded to whole metres), or `None` when it is near enough already.
pub fn local_origin(mesh: &Mesh) -> Option<Vector3<f64>> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let centre = Vector3::from_fn(|k, _| (0.5 * (lo[k] + hi[k])).round());
    (centre.norm() > FAR_M).then_some(centre)
}

/// Moves `mesh` and `axis` by −`origin`.
pub fn shift(
    mesh: &mut Mesh,
    axis: Option<Axis>,
    origin: &Vector3<f64>,
) -> Result<Option<Axis>, FlightError> {
    for v in &mut mesh.vertices {
        for k in 0..3 {
            v[k] -= origin[k];
        }
    }
    axis.map(|a| {
        let points: Vec<Point3<f64>> = a.samples().iter().map(|s| s.position - origin).collect();
        let radii: Option<Vec<f64>> = a.samples().iter().map(|s| s.radius_m).collect();
        Axis::from_points(&points, radii.as_deref(), a.is_closed()).map_err(FlightError::ShiftAxis)
    })
    .transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube_at(offset: [f64; 3]) -> Mesh {
        let mut vertices = Vec::new();
        for x in [0.0, 10.0] {
            for k in 0..8 {
                let a = k as f64 * core::f64::consts::TAU / 8.0;
                vertices.push([
                    offset[0] + x,
                    offset[1] + 2.0 * a.cos(),
                    offset[2] + 2.0 * a.sin(),
                ]);
            }
        }
        let triangles = (0..8u32)
            .flat_map(|k| {
                let n = (k + 1) % 8;
                [[k, n, k + 8], [n, n + 8, k + 8]]
            })
            .collect();
        Mesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn only_a_far_mesh_is_shifted_next_to_the_origin() {
        assert_eq!(local_origin(&tube_at([100.0, 200.0, 0.0])), None);
        let mut far = tube_at([500_000.0, 9_000_000.0, 300.0]);
        let o = local_origin(&far).expect("far");
        assert_eq!(o, Vector3::new(500_005.0, 9_000_000.0, 300.0));
        let axis = Axis::from_points(
            &[
                Point3::new(500_000.0, 9_000_000.0, 300.0),
                Point3::new(500_010.0, 9_000_000.0, 300.0),
            ],
            None,
            false,
        )
        .unwrap();
        let local = shift(&mut far, Some(axis), &o).unwrap().unwrap();
        assert_eq!(far.vertices[0], [-5.0, 2.0, 0.0]);
        assert_eq!(local.samples()[0].position, Point3::new(-5.0, 0.0, 0.0));
        assert!((local.length_m() - 10.0).abs() < 1e-9);
    }
}
