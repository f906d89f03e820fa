//! What a network is made of: passages (a centre line through nodes with a section and two
//! ends) and chambers, the roughness, and the meshing grid.

use nalgebra::Point3;

use super::NetworkError;
use super::section::{End, Section};
use crate::tunnel::spline;

/// Default spacing of the meshing grid, m (ranges within a few cm of the analytic wall).
pub const DEFAULT_GRID_M: f64 = 0.1;
/// The grid must put at least this many cells across a section's smallest half-extent.
pub const CELLS_PER_HALF_EXTENT: f64 = 6.0;
/// Spacing of the straight pieces a smooth centre line is cut into, m.
pub const SMOOTH_STEP_M: f64 = 0.5;
/// Largest half-extent of a chamber, m.
pub const MAX_CHAMBER_HALF_EXTENT_M: f64 = 40.0;
/// Steepest centre line: |vertical component of the unit tangent|.
pub const MAX_TANGENT_Z: f64 = 0.7;

/// A passage: a centre line through `nodes` (straight between them, or a smooth spline
/// through them), one section all along, and how each end finishes.
#[derive(Debug, Clone, PartialEq)]
pub struct PassageSpec {
    /// Name, for errors.
    pub name: String,
    /// Nodes of the centre line, m (two or more; grades allowed).
    pub nodes: Vec<Point3<f64>>,
    /// Cross-section.
    pub section: Section,
    /// Centripetal Catmull-Rom through the nodes instead of straight lines between them.
    pub smooth: bool,
    /// How the passage ends at its first and its last node.
    pub ends: [End; 2],
}

/// The shape of a chamber, in its own frame (x ahead along its yaw, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChamberShape {
    /// A box with rounded edges and corners.
    RoundedBox {
        /// Half the length, width and height, m.
        half_extents_m: [f64; 3],
        /// Radius of the rounding, m (0 ≤ r ≤ smallest half-extent).
        corner_radius_m: f64,
    },
    /// An ellipsoid.
    Ellipsoid {
        /// Semi-axes along x, y, z, m.
        semi_axes_m: [f64; 3],
    },
}

/// A chamber: a larger void the passages run into.
#[derive(Debug, Clone, PartialEq)]
pub struct ChamberSpec {
    /// Name, for errors.
    pub name: String,
    /// Centre, m.
    pub centre: Point3<f64>,
    /// Heading of the chamber's x axis, rad from +x toward +y.
    pub yaw_rad: f64,
    /// Shape and size.
    pub shape: ChamberShape,
}

/// A tunnel network: the free space is the union of its passages and chambers, its wall
/// displaced by seeded noise. Equal specs give bit-identical meshes.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkSpec {
    /// The passages.
    pub passages: Vec<PassageSpec>,
    /// The chambers.
    pub chambers: Vec<ChamberSpec>,
    /// Peak wall displacement as a fraction of the narrowest passage's smallest half-extent
    /// (0 = smooth, at most 0.4), from [`WallNoise`](crate::tunnel::WallNoise).
    pub roughness: f64,
    /// Seed of the roughness.
    pub seed: u64,
    /// Spacing of the meshing grid, m.
    pub grid_m: f64,
}

impl PassageSpec {
    /// A passage of straight pieces between `nodes`.
    pub fn straight(name: &str, nodes: &[Point3<f64>], section: Section, ends: [End; 2]) -> Self {
        PassageSpec {
            name: name.to_string(),
            nodes: nodes.to_vec(),
            section,
            smooth: false,
            ends,
        }
    }

    /// The centre line as a polyline: the nodes, or the spline through them every
    /// [`SMOOTH_STEP_M`].
    pub fn centre_line(&self) -> Vec<Point3<f64>> {
        if !self.smooth || self.nodes.len() < 3 {
            return self.nodes.clone();
        }
        let radii = vec![0.0; self.nodes.len()];
        let dense = spline::dense(&self.nodes, &radii, false);
        spline::resample(&dense, false, SMOOTH_STEP_M)
            .into_iter()
            .map(|(p, _)| p)
            .collect()
    }

    fn validate(&self) -> Result<(), NetworkError> {
        let what = format!("passage {:?}", self.name);
        self.section.validate(&what)?;
        if self.nodes.len() < 2 {
            return Err(NetworkError::TooFewNodes {
                passage: self.name.clone(),
                count: self.nodes.len(),
            });
        }
        for (i, p) in self.nodes.iter().enumerate() {
            if !p.coords.iter().all(|c| c.is_finite()) {
                return Err(NetworkError::NonFinite(format!("{what} node {i}")));
            }
        }
        for w in self.centre_line().windows(2) {
            let d = w[1] - w[0];
            if d.norm() < 1e-6 {
                return Err(NetworkError::RepeatedNode(what));
            }
            if (d.z / d.norm()).abs() > MAX_TANGENT_Z {
                return Err(NetworkError::TooSteep {
                    passage: self.name.clone(),
                    grade: d.z / d.xy().norm(),
                });
            }
        }
        Ok(())
    }
}

impl ChamberSpec {
    fn validate(&self) -> Result<(), NetworkError> {
        let what = format!("chamber {:?}", self.name);
        if !(self.centre.coords.iter().all(|c| c.is_finite()) && self.yaw_rad.is_finite()) {
            return Err(NetworkError::NonFinite(what));
        }
        let sizes = match self.shape {
            ChamberShape::RoundedBox {
                half_extents_m: h,
                corner_radius_m: r,
            } => {
                let smallest = h[0].min(h[1]).min(h[2]);
                NetworkError::check(
                    format!("{what}: corner_radius_m"),
                    r,
                    (0.0..=smallest).contains(&r),
                    "0 ≤ r ≤ smallest half-extent",
                )?;
                h
            }
            ChamberShape::Ellipsoid { semi_axes_m } => semi_axes_m,
        };
        for s in sizes {
            NetworkError::check(
                format!("{what}: half-extent"),
                s,
                (1.0..=MAX_CHAMBER_HALF_EXTENT_M).contains(&s),
                "1 ≤ x ≤ 40 m",
            )?;
        }
        Ok(())
    }

    fn min_half_extent_m(&self) -> f64 {
        let h = match self.shape {
            ChamberShape::RoundedBox { half_extents_m, .. } => half_extents_m,
            ChamberShape::Ellipsoid { semi_axes_m } => semi_axes_m,
        };
        h[0].min(h[1]).min(h[2])
    }
}

impl NetworkSpec {
    /// A smooth network of these pieces on the default grid.
    pub fn new(passages: Vec<PassageSpec>, chambers: Vec<ChamberSpec>) -> NetworkSpec {
        NetworkSpec {
            passages,
            chambers,
            roughness: 0.0,
            seed: 0,
            grid_m: DEFAULT_GRID_M,
        }
    }

    /// The smallest half-extent of any passage section or chamber, m.
    pub fn min_half_extent_m(&self) -> f64 {
        let p = self.passages.iter().map(|p| p.section.min_half_extent_m());
        let c = self.chambers.iter().map(ChamberSpec::min_half_extent_m);
        p.chain(c).fold(f64::INFINITY, f64::min)
    }

    /// The noise's length scale: the narrowest passage's smallest half-extent, m.
    pub fn noise_radius_m(&self) -> f64 {
        let p = self.passages.iter().map(|p| p.section.min_half_extent_m());
        let narrowest = p.fold(f64::INFINITY, f64::min);
        if narrowest.is_finite() {
            narrowest
        } else {
            self.min_half_extent_m()
        }
    }

    /// Checks every piece, the roughness and the grid.
    pub fn validate(&self) -> Result<(), NetworkError> {
        if self.passages.is_empty() && self.chambers.is_empty() {
            return Err(NetworkError::Empty);
        }
        self.passages.iter().try_for_each(PassageSpec::validate)?;
        self.chambers.iter().try_for_each(ChamberSpec::validate)?;
        NetworkError::check(
            "roughness".to_string(),
            self.roughness,
            (0.0..=0.4).contains(&self.roughness),
            "0 ≤ x ≤ 0.4",
        )?;
        NetworkError::check(
            "grid_m".to_string(),
            self.grid_m,
            (0.02..=0.5).contains(&self.grid_m),
            "0.02 ≤ grid ≤ 0.5 m",
        )?;
        let narrowest_m = self.min_half_extent_m();
        let max_grid_m = narrowest_m / CELLS_PER_HALF_EXTENT;
        if self.grid_m > max_grid_m + 1e-12 {
            return Err(NetworkError::GridTooCoarse {
                grid_m: self.grid_m,
                narrowest_m,
                max_grid_m,
            });
        }
        Ok(())
    }
}
