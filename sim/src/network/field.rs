//! The free space of a network as one signed field: the union (minimum) of its pieces'
//! values, less the seeded wall noise; and how it is culled per meshing chunk.

use nalgebra::Point3;

use super::NetworkError;
use super::primitive::{Chamber, Segment};
use super::section::End;
use super::spec::NetworkSpec;
use crate::mesh::implicit::{ChunkedField, Grid};
use crate::tunnel::WallNoise;

/// Rock left around the pieces' boxes before the edge of the meshed region, m (on top of
/// the roughness and two cells).
const ROCK_PAD_M: f64 = 0.5;

/// One piece of free space.
#[derive(Debug, Clone, PartialEq)]
enum Piece {
    Segment(Segment),
    Chamber(Chamber),
}

impl Piece {
    fn value(&self, p: &Point3<f64>) -> f64 {
        match self {
            Piece::Segment(s) => s.value(p),
            Piece::Chamber(c) => c.value(p),
        }
    }
}

/// The signed field of a validated [`NetworkSpec`]: negative in the free space.
pub struct FreeSpace {
    pieces: Vec<Piece>,
    noise: WallNoise,
    amplitude_m: f64,
    grid_m: f64,
    /// A bound on how far the field's gradient exceeds 1 because of the noise.
    noise_slope: f64,
}

impl FreeSpace {
    /// The field of `spec` (validated here).
    pub fn new(spec: &NetworkSpec) -> Result<FreeSpace, NetworkError> {
        spec.validate()?;
        let mut pieces = Vec::new();
        for passage in &spec.passages {
            let line = passage.centre_line();
            let last = line.len() - 2;
            for (i, w) in line.windows(2).enumerate() {
                let before = if i == 0 { passage.ends[0] } else { End::Round };
                let after = if i == last {
                    passage.ends[1]
                } else {
                    End::Round
                };
                let seg = Segment::new(w[0], w[1], passage.section, [before, after]);
                pieces.push(Piece::Segment(seg));
            }
        }
        pieces.extend(
            spec.chambers
                .iter()
                .map(|c| Piece::Chamber(Chamber::new(c))),
        );
        let radius_m = spec.noise_radius_m();
        Ok(FreeSpace {
            pieces,
            noise: WallNoise::new(spec.seed, radius_m),
            amplitude_m: spec.roughness * radius_m,
            grid_m: spec.grid_m,
            // WallNoise's gradient is at most about 4.3 / radius; with margin.
            noise_slope: 6.0 * spec.roughness,
        })
    }

    /// The field at `p`, m (negative in free space).
    pub fn value(&self, p: &Point3<f64>) -> f64 {
        let smooth = self
            .pieces
            .iter()
            .map(|x| x.value(p))
            .fold(f64::INFINITY, f64::min);
        smooth - self.roughness_at(p)
    }

    fn roughness_at(&self, p: &Point3<f64>) -> f64 {
        if self.amplitude_m > 0.0 {
            self.amplitude_m * self.noise.at([p.x, p.y, p.z])
        } else {
            0.0
        }
    }

    /// Whether some passage has an open end (the mesh is then open there).
    pub fn has_open_end(&self) -> bool {
        self.pieces
            .iter()
            .any(|p| matches!(p, Piece::Segment(s) if s.is_open()))
    }

    /// The meshing grid: the pieces' boxes with rock around them, in whole chunks. Open
    /// ends run on to its edge.
    pub fn grid(&self) -> Result<Grid, NetworkError> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut grow = |a: [f64; 3], b: [f64; 3]| {
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        };
        for piece in &self.pieces {
            match piece {
                Piece::Segment(s) => {
                    for e in s.ends() {
                        let r = s.reach_m();
                        grow([e.x - r, e.y - r, e.z - r], [e.x + r, e.y + r, e.z + r]);
                    }
                }
                Piece::Chamber(c) => {
                    let (a, b) = c.bounds();
                    grow(a, b);
                }
            }
        }
        let pad = self.amplitude_m + 2.0 * self.grid_m + ROCK_PAD_M;
        let lo = lo.map(|x| x - pad);
        let hi = hi.map(|x| x + pad);
        Ok(Grid::covering(lo, hi, self.grid_m)?)
    }
}

impl ChunkedField for FreeSpace {
    /// Skips a box the surface cannot reach (every piece's value is 1-Lipschitz and the noise
    /// is bounded by its amplitude), and keeps only the pieces that can be the nearest near
    /// the surface inside it: the others cannot change a value that Surface Nets reads.
    fn chunk(&self, lo: [f64; 3], hi: [f64; 3]) -> Option<impl Fn([f64; 3]) -> f64 + '_> {
        let centre = Point3::from(std::array::from_fn(|k| 0.5 * (lo[k] + hi[k])));
        let reach = (0..3)
            .map(|k| (0.5 * (hi[k] - lo[k])).powi(2))
            .sum::<f64>()
            .sqrt();
        let values: Vec<f64> = self.pieces.iter().map(|p| p.value(&centre)).collect();
        let union = values.iter().copied().fold(f64::INFINITY, f64::min);
        if union.abs() > reach + self.amplitude_m + self.grid_m {
            return None;
        }
        let near_m = self.amplitude_m + 4.0 * self.grid_m * (1.0 + self.noise_slope);
        let kept: Vec<&Piece> = self
            .pieces
            .iter()
            .zip(&values)
            .filter(|(_, v)| *v - reach <= near_m)
            .map(|(p, _)| p)
            .collect();
        Some(move |p: [f64; 3]| {
            let p = Point3::from(p);
            let smooth = kept
                .iter()
                .map(|x| x.value(&p))
                .fold(f64::INFINITY, f64::min);
            smooth - self.roughness_at(&p)
        })
    }
}
