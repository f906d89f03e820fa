//! `PointCloud`: the fixed-capacity 3D point buffer that fusion fills and
//! every later step reads.

use tunnel_ipc::MAX_BEAMS;

/// Capacity of a [`PointCloud`]: every beam of both LiDARs.
pub const MAX_POINTS: usize = 2 * MAX_BEAMS;

/// 3D points (x, y, z in metres) of one frame, top LiDAR's ring first, then the
/// bottom LiDAR's ring.
///
/// The frame of the points (body or stabilized) is the caller's: fusion fills
/// it in the stabilized frame (z against gravity, x the horizontal heading).
#[derive(Clone)]
pub struct PointCloud {
    points: [[f32; 3]; MAX_POINTS],
    len: usize,
    top_len: usize,
}

impl Default for PointCloud {
    fn default() -> Self {
        Self::new()
    }
}

impl PointCloud {
    /// An empty cloud (the buffer is allocated inline: about 26 kB).
    pub const fn new() -> Self {
        Self {
            points: [[0.0; 3]; MAX_POINTS],
            len: 0,
            top_len: 0,
        }
    }

    /// Removes every point.
    pub fn clear(&mut self) {
        self.len = 0;
        self.top_len = 0;
    }

    /// Appends a point; returns `false` (and drops it) when the cloud is full.
    pub fn push(&mut self, p: [f32; 3]) -> bool {
        if self.len >= MAX_POINTS {
            return false;
        }
        self.points[self.len] = p;
        self.len += 1;
        true
    }

    /// Marks every point pushed so far as the top LiDAR's ring.
    pub fn end_top_ring(&mut self) {
        self.top_len = self.len;
    }

    /// All points.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points[..self.len]
    }

    /// Points of the top LiDAR's ring.
    pub fn top(&self) -> &[[f32; 3]] {
        &self.points[..self.top_len.min(self.len)]
    }

    /// Points of the bottom LiDAR's ring.
    pub fn bottom(&self) -> &[[f32; 3]] {
        &self.points[self.top_len.min(self.len)..self.len]
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the cloud holds no point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_split_and_capacity_holds() {
        let mut c = PointCloud::new();
        assert!(c.push([1.0, 0.0, 0.0]));
        c.end_top_ring();
        assert!(c.push([2.0, 0.0, 0.0]));
        assert_eq!(c.top(), &[[1.0, 0.0, 0.0]]);
        assert_eq!(c.bottom(), &[[2.0, 0.0, 0.0]]);
        for _ in 0..MAX_POINTS {
            c.push([0.0; 3]);
        }
        assert_eq!(c.len(), MAX_POINTS);
        assert!(!c.push([0.0; 3]));
        c.clear();
        assert!(c.is_empty() && c.top().is_empty() && c.bottom().is_empty());
    }
}
