//! Simplify: Ramer–Douglas–Peucker on the closed section polygon (paper,
//! "Estimating the Safest Spot and Speed": at least 10× fewer edges before
//! polylabel).
//!
//! Iterative with a fixed-capacity stack of index ranges, no recursion and no
//! allocation. A closed ring is split at vertex 0 and the vertex farthest from
//! it; both are kept and the two chains (0 → far, far → back to 0) are
//! simplified. Every dropped vertex lies within ε of the segment that replaces
//! it, so the simplified boundary is within ε of the original (which can move
//! the inscribed radius by up to ε either way).
//!
//! ```
//! use tunnel_tasks::{rdp::*, section::SectionPolygon};
//! let square_ish: [[f32; 2]; 8] = [
//!     [1.0, -1.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.001],
//!     [-1.0, 1.0], [-1.0, 0.0], [-1.0, -1.0], [0.0, -1.0],
//! ];
//! let mut rdp = Rdp::new();
//! let mut out = SectionPolygon::new();
//! let report = rdp.step(&square_ish, DEFAULT_EPSILON_M, &mut out).unwrap();
//! assert_eq!(out.as_slice(), &[[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]]);
//! assert_eq!((report.vertices_in, report.vertices_out), (8, 4));
//! ```

use crate::section::{SECTION_BINS, SectionPolygon};
use thiserror::Error;

/// Default tolerance ε, m: larger than the LiDAR noise (~1–3 cm), small
/// against the UAV's clearance; cuts a 360-vertex section of a 2–5 m radius
/// tunnel to 14–22 vertices (sagitta R·(1 − cos(π/k)) = ε).
pub const DEFAULT_EPSILON_M: f32 = 0.05;

/// Capacity of the index-range stack: the ranges on it are disjoint, so
/// there are never more than the vertex count.
const STACK_CAPACITY: usize = SECTION_BINS + 2;

/// Errors of [`Rdp::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RdpError {
    /// Fewer than 3 vertices: not a polygon.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// More vertices than a [`SectionPolygon`] holds.
    #[error("at most {SECTION_BINS} vertices, got {0}")]
    TooManyVertices(usize),
    /// A vertex is NaN or infinite.
    #[error("vertex {0} is not finite")]
    NonFiniteVertex(usize),
    /// ε is negative or not finite.
    #[error("epsilon must be finite and >= 0")]
    InvalidEpsilon,
}

/// Vertex counts before and after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RdpReport {
    /// Vertices of the input ring.
    pub vertices_in: usize,
    /// Vertices kept.
    pub vertices_out: usize,
}

/// The simplify task: its stack and keep-flags are preallocated.
#[derive(Debug, Clone)]
pub struct Rdp {
    stack: heapless::Vec<(u16, u16), STACK_CAPACITY>,
    keep: [bool; SECTION_BINS],
}

impl Default for Rdp {
    fn default() -> Self {
        Self::new()
    }
}

impl Rdp {
    /// A simplifier with an empty stack.
    pub fn new() -> Self {
        Self {
            stack: heapless::Vec::new(),
            keep: [false; SECTION_BINS],
        }
    }

    /// Simplifies the closed ring `ring` (the last vertex connects back to the
    /// first) with tolerance `epsilon_m` into `out` (cleared first), keeping
    /// the input's order. Vertex 0 is always kept.
    pub fn step(
        &mut self,
        ring: &[[f32; 2]],
        epsilon_m: f32,
        out: &mut SectionPolygon,
    ) -> Result<RdpReport, RdpError> {
        out.clear();
        let n = ring.len();
        if n < 3 {
            return Err(RdpError::TooFewVertices(n));
        }
        if n > SECTION_BINS {
            return Err(RdpError::TooManyVertices(n));
        }
        if !(epsilon_m.is_finite() && epsilon_m >= 0.0) {
            return Err(RdpError::InvalidEpsilon);
        }
        if let Some(i) = ring
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(RdpError::NonFiniteVertex(i));
        }
        let keep = &mut self.keep[..n];
        keep.fill(false);
        // Split the ring at vertex 0 and the vertex farthest from it.
        let origin = ring[0];
        let far = (1..n)
            .max_by(|&a, &b| dist2(ring[a], origin).total_cmp(&dist2(ring[b], origin)))
            .unwrap_or(1);
        keep[0] = true;
        keep[far] = true;
        self.stack.clear();
        // Index n stands for vertex 0 again (closing the ring); n ≤ 360 fits u16.
        let _ = self.stack.push((0, far as u16));
        let _ = self.stack.push((far as u16, n as u16));
        let eps2 = epsilon_m * epsilon_m;
        // Each iteration either retires a range or keeps one more vertex: ≤ 2n.
        for _ in 0..2 * STACK_CAPACITY {
            let Some((a, b)) = self.stack.pop() else {
                break;
            };
            let (a, b) = (a as usize, b as usize);
            if b <= a + 1 {
                continue;
            }
            let (pa, pb) = (ring[a], ring[b % n]);
            let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
            let len2 = dx * dx + dy * dy;
            let inv_len2 = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
            let mut worst = (0.0f32, a);
            for (i, &p) in ring.iter().enumerate().take(b).skip(a + 1) {
                // segment_dist2 with the division hoisted out of the loop.
                let (wx, wy) = (p[0] - pa[0], p[1] - pa[1]);
                let t = ((wx * dx + wy * dy) * inv_len2).clamp(0.0, 1.0);
                let (ex, ey) = (wx - t * dx, wy - t * dy);
                let d2 = ex * ex + ey * ey;
                if d2 > worst.0 {
                    worst = (d2, i);
                }
            }
            if worst.0 > eps2 {
                let i = worst.1;
                keep[i] = true;
                // Both fit: the ranges on the stack stay disjoint.
                let _ = self.stack.push((a as u16, i as u16));
                let _ = self.stack.push((i as u16, b as u16));
            }
        }
        for (v, _) in ring.iter().zip(keep.iter()).filter(|(_, k)| **k) {
            let _ = out.push(*v);
        }
        Ok(RdpReport {
            vertices_in: n,
            vertices_out: out.len(),
        })
    }
}

fn dist2(a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    dx * dx + dy * dy
}

/// Squared distance from `p` to the segment `a`–`b`, m².
pub fn segment_dist2(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist2(p, [a[0] + t * dx, a[1] + t * dy])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_input() {
        let mut r = Rdp::new();
        let mut out = SectionPolygon::new();
        assert_eq!(
            r.step(&[[0.0; 2]; 2], 0.1, &mut out),
            Err(RdpError::TooFewVertices(2))
        );
        assert_eq!(
            r.step(&[[0.0; 2]; 361], 0.1, &mut out),
            Err(RdpError::TooManyVertices(361))
        );
        assert_eq!(
            r.step(&[[0.0; 2]; 3], -1.0, &mut out),
            Err(RdpError::InvalidEpsilon)
        );
        let bad = [[0.0, 0.0], [1.0, f32::NAN], [0.0, 1.0]];
        assert_eq!(
            r.step(&bad, 0.1, &mut out),
            Err(RdpError::NonFiniteVertex(1))
        );
    }

    #[test]
    fn zero_epsilon_drops_only_collinear_vertices() {
        let ring = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut r = Rdp::new();
        let mut out = SectionPolygon::new();
        let rep = r.step(&ring, 0.0, &mut out).unwrap();
        assert_eq!(
            out.as_slice(),
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
        );
        assert_eq!((rep.vertices_in, rep.vertices_out), (5, 4));
    }
}
