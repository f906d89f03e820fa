//! The *passage* of a generated tunnel: the centre line of its wall as built (the centroids of
//! the mesh's vertex rings), as opposed to the smooth axis the wall was swept around. On a
//! rough tunnel the two part: the roughness noise pushes whole sections sideways, so over a
//! few metres the way the tunnel actually runs turns away from the axis by several degrees.

use nalgebra::Point3;

use super::{Axis, Tunnel};

/// Ring centroids of a swept tunnel, one per ring, equally spaced along the axis.
#[derive(Debug, Clone)]
pub struct Passage {
    axis: Axis,
    centroids: Vec<Point3<f64>>,
    ring_step_m: f64,
    closed: bool,
}

impl Passage {
    /// The passage of `tunnel`, whose mesh was swept with `segments` vertices per ring (the
    /// ring vertices come first in the mesh, ring after ring; cap centres follow).
    pub fn new(tunnel: &Tunnel, segments: usize) -> Passage {
        let m = segments.max(1);
        let v = &tunnel.mesh.vertices;
        let rings = v.len() / m;
        let centroids: Vec<Point3<f64>> = (0..rings)
            .map(|k| {
                let mut c = [0.0; 3];
                for p in &v[k * m..(k + 1) * m] {
                    for i in 0..3 {
                        c[i] += p[i] / m as f64;
                    }
                }
                Point3::from(c)
            })
            .collect();
        let closed = tunnel.axis.is_closed();
        let spans = if closed {
            rings
        } else {
            rings.saturating_sub(1)
        };
        Passage {
            axis: tunnel.axis.clone(),
            ring_step_m: tunnel.axis.length_m() / spans.max(1) as f64,
            centroids,
            closed,
        }
    }

    /// Centroid at arc length `s_m` along the axis (linear between rings), m.
    pub fn at(&self, s_m: f64) -> Point3<f64> {
        let n = self.centroids.len();
        if n == 0 {
            return Point3::origin();
        }
        let x = s_m / self.ring_step_m;
        let (i, f) = if self.closed {
            let x = x.rem_euclid(n as f64);
            (x.floor() as usize % n, x.fract())
        } else {
            let x = x.clamp(0.0, (n - 1) as f64);
            ((x.floor() as usize).min(n - 1), x.fract())
        };
        let j = if self.closed {
            (i + 1) % n
        } else {
            (i + 1).min(n - 1)
        };
        self.centroids[i] + (self.centroids[j] - self.centroids[i]) * f
    }

    /// How far the passage turns away from the axis around `s_m`, rad: the horizontal heading
    /// of the passage's chord over `window_m` centred on `s_m` minus that of the axis' chord
    /// over the same stretch (positive: the passage runs to the left of the axis).
    pub fn deviation_rad(&self, s_m: f64, window_m: f64) -> f64 {
        let (a, b) = (s_m - 0.5 * window_m, s_m + 0.5 * window_m);
        let heading = |p: Point3<f64>, q: Point3<f64>| (q.y - p.y).atan2(q.x - p.x);
        let passage = heading(self.at(a), self.at(b));
        let axis = heading(self.axis.at(a).position, self.axis.at(b).position);
        super::wrap_pi(passage - axis)
    }

    /// The yaw relative to the passage of a UAV at `s_m` whose yaw relative to the axis is
    /// `psi_d_axis_rad`, rad (the passage's direction taken over `window_m`).
    pub fn psi_d_rad(&self, psi_d_axis_rad: f64, s_m: f64, window_m: f64) -> f64 {
        super::wrap_pi(psi_d_axis_rad - self.deviation_rad(s_m, window_m))
    }
}

#[cfg(test)]
mod tests {
    use super::Passage;
    use crate::tunnel::{Shape, TunnelSpec, generate};

    fn rms_deviation_deg(roughness: f64, shape: Shape) -> f64 {
        let mut spec = TunnelSpec::new(shape);
        spec.roughness = roughness;
        spec.seed = 4;
        let t = generate(&spec).expect("tunnel");
        let p = Passage::new(&t, spec.segments);
        let len = t.axis.length_m();
        let n = 200;
        let sq: f64 = (0..n)
            .map(|k| {
                let s = 5.0 + (len - 10.0) * k as f64 / (n - 1) as f64;
                p.deviation_rad(s, 4.0).to_degrees().powi(2)
            })
            .sum();
        (sq / n as f64).sqrt()
    }

    #[test]
    fn a_smooth_tunnel_runs_along_its_axis() {
        for shape in [Shape::Straight, Shape::S, Shape::Eight] {
            let name = format!("{shape:?}");
            let d = rms_deviation_deg(0.0, shape);
            assert!(d < 0.1, "{name}: {d}°");
        }
    }

    #[test]
    fn roughness_turns_the_passage_away_from_the_axis() {
        let (mild, strong) = (
            rms_deviation_deg(0.1, Shape::S),
            rms_deviation_deg(0.4, Shape::S),
        );
        assert!(mild > 0.2 && strong > 2.0 * mild, "{mild}° {strong}°");
    }

    #[test]
    fn centroids_follow_the_axis_between_rings_and_around_a_circuit() {
        let spec = TunnelSpec::new(Shape::Eight);
        let t = generate(&spec).expect("eight");
        let p = Passage::new(&t, spec.segments);
        let len = t.axis.length_m();
        for s in [0.0, 0.37, len * 0.5, len - 0.1, len + 0.37, -0.37] {
            let d = (p.at(s) - t.axis.at(s).position).norm();
            assert!(d < 0.02, "s {s}: {d} m");
        }
    }
}
