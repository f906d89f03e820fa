//! Polylabel: the pole of inaccessibility of the simplified section — the
//! centre c = (yc, zc) and radius rc of the largest circle C inside it
//! (Garcia-Castellanos & Lombardo 2007; Agafonkin's quadtree search, as in
//! the paper's "Estimating the Safest Spot and Speed").
//!
//! Cells are probed at their centres; a cell of half-size h whose centre is
//! at signed distance d from the boundary cannot hold a point better than
//! d + h·√2, and the cell with the best such bound is split first (a
//! fixed-capacity `heapless` max-heap). The search differs from the
//! `polylabel` crate where that one is unsafe for flight:
//!
//! - the search starts from **one** cell covering the bounding box (not a
//!   grid of min(width, height) cells, which for a thin polygon is
//!   unbounded), and at most [`MAX_PROBED_CELLS`] cells are ever probed: the
//!   worst case is bounded, and `converged` says whether the precision was
//!   reached before that cap;
//! - a zero-area or collinear polygon is an error ([`PolylabelError::Degenerate`]),
//!   not the point (0, 0) — which in the UAV's frame would read "you are at
//!   the safest spot";
//! - a non-finite vertex is an error, not a panic or a wrong answer;
//! - if no probed point lies inside the polygon, that is an error too.
//!
//! ```
//! use tunnel_tasks::polylabel::*;
//! let square = [[-1.0, -1.0], [3.0, -1.0], [3.0, 3.0], [-1.0, 3.0]];
//! let c = Polylabel::new().step(&square, DEFAULT_PRECISION_M).unwrap();
//! assert!((c.center_m[0] - 1.0).abs() <= 0.01 && (c.center_m[1] - 1.0).abs() <= 0.01);
//! assert!((c.radius_m - 2.0).abs() <= 0.01 && c.converged);
//! assert_eq!(Polylabel::new().step(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], 0.01), Err(PolylabelError::Degenerate));
//! ```

use core::cmp::Ordering;
use heapless::binary_heap::{BinaryHeap, Max};
use thiserror::Error;

/// Hard cap on probed cells per call (and the heap's capacity): bounds the
/// worst-case time to MAX_PROBED_CELLS × vertices distance evaluations.
pub const MAX_PROBED_CELLS: usize = 1024;

/// Default precision of rc, m (1 cm).
pub const DEFAULT_PRECISION_M: f32 = 0.01;

/// A polygon whose |area| is below this fraction of its bounding box's
/// squared longest side is treated as degenerate (collinear).
const DEGENERATE_AREA_RATIO: f32 = 1e-6;

/// Errors of [`Polylabel::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PolylabelError {
    /// Fewer than 3 vertices.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// More than [`MAX_POLYGON_VERTICES`] vertices.
    #[error("at most {MAX_POLYGON_VERTICES} vertices, got {0}")]
    TooManyVertices(usize),
    /// A vertex is NaN or infinite.
    #[error("vertex {0} is not finite")]
    NonFiniteVertex(usize),
    /// Zero area (all vertices collinear or coincident): no free space known.
    #[error("degenerate polygon (zero area)")]
    Degenerate,
    /// The precision is not a positive finite number.
    #[error("precision must be finite and > 0")]
    InvalidPrecision,
    /// No probed point lies inside the polygon (e.g. extremely thin, cap hit).
    #[error("no interior point found within the probe cap")]
    NoInteriorPoint,
}

/// The largest inscribed circle C found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InscribedCircle {
    /// Centre c = (yc, zc) in the section plane, m.
    pub center_m: [f32; 2],
    /// Radius rc (distance from c to the nearest edge), m.
    pub radius_m: f32,
    /// True if the precision was reached before the probe cap.
    pub converged: bool,
    /// Cells probed (≤ [`MAX_PROBED_CELLS`]).
    pub probed_cells: usize,
}

/// One quadtree cell: centre, half size, signed distance, bound.
#[derive(Debug, Clone, Copy)]
struct Cell {
    x: f32,
    y: f32,
    half: f32,
    dist: f32,
    bound: f32,
}

impl Cell {
    fn probe(x: f32, y: f32, half: f32, edges: &Edges) -> Self {
        let dist = edges.signed_distance([x, y]);
        Self {
            x,
            y,
            half,
            dist,
            bound: dist + half * core::f32::consts::SQRT_2,
        }
    }
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    fn cmp(&self, other: &Self) -> Ordering {
        self.bound.total_cmp(&other.bound)
    }
}

/// Largest polygon accepted (a full, unsimplified section).
pub const MAX_POLYGON_VERTICES: usize = crate::section::SECTION_BINS;

/// Lanes of the distance loop.
const LANES: usize = 4;

/// [`LANES`] edges in structure-of-arrays layout. Edge k runs from vertex b
/// to vertex a.
#[derive(Debug, Clone, Copy, Default)]
struct EdgeBlock {
    /// x and y of the end vertex a.
    ax: [f32; LANES],
    ay: [f32; LANES],
    /// b − a.
    dx: [f32; LANES],
    dy: [f32; LANES],
    /// 1 / |b − a|² (0 for a zero-length edge).
    inv_len2: [f32; LANES],
    /// y of the start vertex b (exact, for the crossing test).
    by: [f32; LANES],
    /// (b.x − a.x) / (b.y − a.y), or 0 for a horizontal edge (never crossed).
    slope: [f32; LANES],
}

/// The edge table of one polygon, in blocks of [`LANES`] edges so the
/// per-cell distance has no division and vectorizes.
#[derive(Debug, Clone)]
struct Edges {
    blocks: [EdgeBlock; MAX_POLYGON_VERTICES / LANES],
    used_blocks: usize,
}

impl Edges {
    fn new() -> Self {
        Self {
            blocks: [EdgeBlock::default(); MAX_POLYGON_VERTICES / LANES],
            used_blocks: 0,
        }
    }

    /// Prepares the closed ring `polygon` (3 ≤ len ≤ MAX_POLYGON_VERTICES).
    fn prepare(&mut self, polygon: &[[f32; 2]]) {
        let n = polygon.len().min(MAX_POLYGON_VERTICES);
        self.used_blocks = n.div_ceil(LANES);
        // Padding: the point a₀ as a zero-length, horizontal edge — never
        // crossed, and no nearer than the true edges that end there.
        let a0 = polygon[0];
        let mut b = polygon[n - 1];
        let padded = polygon[..n].iter().copied().chain(core::iter::repeat(a0));
        for (i, a) in padded.take(self.used_blocks * LANES).enumerate() {
            let prev = if i < n { b } else { a0 };
            let d = [prev[0] - a[0], prev[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let (blk, lane) = (&mut self.blocks[i / LANES], i % LANES);
            blk.ax[lane] = a[0];
            blk.ay[lane] = a[1];
            blk.dx[lane] = d[0];
            blk.dy[lane] = d[1];
            blk.inv_len2[lane] = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
            blk.by[lane] = prev[1];
            blk.slope[lane] = if d[1] != 0.0 { d[0] / d[1] } else { 0.0 };
            b = a;
        }
    }

    /// Signed distance from `p` to the ring (positive inside, even–odd rule).
    fn signed_distance(&self, p: [f32; 2]) -> f32 {
        let (px, py) = (p[0], p[1]);
        let mut crossings = [0u32; LANES];
        let mut min_d2 = [f32::INFINITY; LANES];
        for blk in &self.blocks[..self.used_blocks] {
            for lane in 0..LANES {
                let (wx, wy) = (px - blk.ax[lane], py - blk.ay[lane]);
                let crosses = ((blk.ay[lane] > py) != (blk.by[lane] > py))
                    & (px < blk.slope[lane] * wy + blk.ax[lane]);
                crossings[lane] += crosses as u32;
                let t =
                    ((wx * blk.dx[lane] + wy * blk.dy[lane]) * blk.inv_len2[lane]).clamp(0.0, 1.0);
                let (ex, ey) = (wx - t * blk.dx[lane], wy - t * blk.dy[lane]);
                min_d2[lane] = min_d2[lane].min(ex * ex + ey * ey);
            }
        }
        let inside = crossings.iter().sum::<u32>() % 2 == 1;
        let d = min_d2.iter().fold(f32::INFINITY, |a, &b| a.min(b)).sqrt();
        if inside { d } else { -d }
    }
}

/// The polylabel task: its cell heap and edge table are preallocated (about 30 kB).
pub struct Polylabel {
    heap: BinaryHeap<Cell, Max, MAX_PROBED_CELLS>,
    edges: Edges,
    max_probes: usize,
}

impl Default for Polylabel {
    fn default() -> Self {
        Self::new()
    }
}

impl Polylabel {
    /// A solver probing at most [`MAX_PROBED_CELLS`] cells per call.
    pub fn new() -> Self {
        Self::with_probe_cap(MAX_PROBED_CELLS)
    }

    /// A solver with a lower probe cap (clamped to 8..=[`MAX_PROBED_CELLS`]).
    pub fn with_probe_cap(max_probes: usize) -> Self {
        Self {
            heap: BinaryHeap::new(),
            edges: Edges::new(),
            max_probes: max_probes.clamp(8, MAX_PROBED_CELLS),
        }
    }

    /// Finds circle C of the closed `polygon` (y, z in m; either winding) to
    /// within `precision_m` of the optimum radius, unless the probe cap stops
    /// the search first (`converged = false`; the best circle found so far is
    /// still a correct inscribed circle, only possibly smaller).
    pub fn step(
        &mut self,
        polygon: &[[f32; 2]],
        precision_m: f32,
    ) -> Result<InscribedCircle, PolylabelError> {
        let n = polygon.len();
        if n < 3 {
            return Err(PolylabelError::TooFewVertices(n));
        }
        if n > MAX_POLYGON_VERTICES {
            return Err(PolylabelError::TooManyVertices(n));
        }
        if let Some(i) = polygon
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(PolylabelError::NonFiniteVertex(i));
        }
        if !(precision_m.is_finite() && precision_m > 0.0) {
            return Err(PolylabelError::InvalidPrecision);
        }
        let (mut min, mut max) = (polygon[0], polygon[0]);
        // Area and centroid relative to vertex 0, to limit cancellation.
        let o = polygon[0];
        let (mut area2, mut cx, mut cy) = (0.0f32, 0.0f32, 0.0f32);
        let mut prev = [polygon[n - 1][0] - o[0], polygon[n - 1][1] - o[1]];
        for &vertex in polygon {
            min = [min[0].min(vertex[0]), min[1].min(vertex[1])];
            max = [max[0].max(vertex[0]), max[1].max(vertex[1])];
            let v = [vertex[0] - o[0], vertex[1] - o[1]];
            let cross = prev[0] * v[1] - v[0] * prev[1];
            area2 += cross;
            cx += (prev[0] + v[0]) * cross;
            cy += (prev[1] + v[1]) * cross;
            prev = v;
        }
        let (w, h) = (max[0] - min[0], max[1] - min[1]);
        let side = w.max(h);
        if !(w > 0.0 && h > 0.0 && (0.5 * area2).abs() > DEGENERATE_AREA_RATIO * side * side) {
            return Err(PolylabelError::Degenerate);
        }

        self.edges.prepare(polygon);
        let edges = &self.edges;
        self.heap.clear();
        let centroid = Cell::probe(
            o[0] + cx / (3.0 * area2),
            o[1] + cy / (3.0 * area2),
            0.0,
            edges,
        );
        let root = Cell::probe(min[0] + 0.5 * w, min[1] + 0.5 * h, 0.5 * side, edges);
        let mut probes = 2;
        let mut best = if root.dist > centroid.dist {
            root
        } else {
            centroid
        };
        let _ = self.heap.push(root);
        let mut converged = true;
        // Bounded: every split probes 4 cells and probes never exceed the cap.
        while let Some(cell) = self.heap.pop() {
            if cell.dist > best.dist {
                best = cell;
            }
            if cell.bound - best.dist <= precision_m {
                continue;
            }
            if probes + 4 > self.max_probes {
                converged = false;
                // Cells still queued were probed already: keep the best of them.
                while let Some(rest) = self.heap.pop() {
                    if rest.dist > best.dist {
                        best = rest;
                    }
                }
                break;
            }
            let q = 0.5 * cell.half;
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let child = Cell::probe(cell.x + sx * q, cell.y + sy * q, q, edges);
                probes += 1;
                if child.dist > best.dist {
                    best = child;
                }
                // Capacity equals the cap on probes, so this cannot fail.
                if self.heap.push(child).is_err() {
                    converged = false;
                }
            }
        }
        if best.dist <= 0.0 {
            return Err(PolylabelError::NoInteriorPoint);
        }
        Ok(InscribedCircle {
            center_m: [best.x, best.y],
            radius_m: best.dist,
            converged,
            probed_cells: probes,
        })
    }
}

/// Signed distance from `p` to the boundary of the closed `polygon`: positive
/// inside (even–odd rule), negative outside, m.
pub fn signed_distance(p: [f32; 2], polygon: &[[f32; 2]]) -> f32 {
    let mut inside = false;
    let mut min_d2 = f32::INFINITY;
    let Some(&last) = polygon.last() else {
        return f32::NEG_INFINITY;
    };
    let mut b = last;
    for &a in polygon {
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        min_d2 = min_d2.min(crate::rdp::segment_dist2(p, a, b));
        b = a;
    }
    let d = min_d2.sqrt();
    if inside { d } else { -d }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_what_breaks_the_polylabel_crate() {
        let mut pl = Polylabel::new();
        assert_eq!(
            pl.step(&[[0.0, 0.0], [1.0, 0.0]], 0.01),
            Err(PolylabelError::TooFewVertices(2))
        );
        // Zero area: the crate answers (0, 0), i.e. "the UAV is at the safest spot".
        let collinear = [[-1.0, -1.0], [0.0, 0.0], [1.0, 1.0], [0.5, 0.5]];
        assert_eq!(pl.step(&collinear, 0.01), Err(PolylabelError::Degenerate));
        let coincident = [[0.0, 0.0]; 5];
        assert_eq!(pl.step(&coincident, 0.01), Err(PolylabelError::Degenerate));
        let flat = [[-1.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert_eq!(pl.step(&flat, 0.01), Err(PolylabelError::Degenerate));
        let nan = [[0.0, 0.0], [1.0, f32::NAN], [0.0, 1.0]];
        assert_eq!(pl.step(&nan, 0.01), Err(PolylabelError::NonFiniteVertex(1)));
        let inf = [[0.0, 0.0], [1.0, 0.0], [f32::INFINITY, 1.0]];
        assert_eq!(pl.step(&inf, 0.01), Err(PolylabelError::NonFiniteVertex(2)));
        let many = [[0.0, 0.0]; MAX_POLYGON_VERTICES + 1];
        assert_eq!(
            pl.step(&many, 0.01),
            Err(PolylabelError::TooManyVertices(MAX_POLYGON_VERTICES + 1))
        );
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(pl.step(&tri, 0.0), Err(PolylabelError::InvalidPrecision));
        assert_eq!(
            pl.step(&tri, f32::NAN),
            Err(PolylabelError::InvalidPrecision)
        );
    }

    #[test]
    fn thin_polygon_is_bounded_and_honest() {
        // 100 m × 1 mm: the crate would start from 100 000 cells.
        let thin = [[0.0, 0.0], [100.0, 0.0], [100.0, 0.001], [0.0, 0.001]];
        let mut pl = Polylabel::new();
        match pl.step(&thin, 1e-5) {
            Ok(c) => {
                assert!(c.probed_cells <= MAX_PROBED_CELLS);
                assert!(c.radius_m > 0.0 && c.radius_m <= 0.0005 + 1e-6);
                assert!((signed_distance(c.center_m, &thin) - c.radius_m).abs() < 1e-6);
            }
            Err(e) => assert_eq!(e, PolylabelError::NoInteriorPoint),
        }
        let c = pl.step(&thin, 0.01).unwrap();
        assert!(c.radius_m > 0.0 && c.probed_cells <= MAX_PROBED_CELLS);
    }

    #[test]
    fn cap_reports_not_converged() {
        let mut pl = Polylabel::with_probe_cap(8);
        let ring: heapless::Vec<[f32; 2], 64> = (0..64)
            .map(|i| {
                let a = i as f32 * core::f32::consts::TAU / 64.0;
                [2.0 * a.cos(), 2.0 * a.sin()]
            })
            .collect();
        let c = pl.step(&ring, 1e-4).unwrap();
        assert!(!c.converged && c.probed_cells <= 8);
        let full = Polylabel::new().step(&ring, 0.01).unwrap();
        assert!(
            full.converged
                && (full.radius_m - 2.0 * (core::f32::consts::PI / 64.0).cos()).abs() <= 0.01
        );
    }

    #[test]
    fn signed_distance_sign_and_value() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!((signed_distance([1.0, 1.0], &sq) - 1.0).abs() < 1e-6);
        assert!((signed_distance([3.0, 1.0], &sq) + 1.0).abs() < 1e-6);
        assert!((signed_distance([0.5, 1.0], &sq) - 0.5).abs() < 1e-6);
    }
}
