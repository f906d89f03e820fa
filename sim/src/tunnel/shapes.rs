//! Node lists for the built-in shapes (before spline smoothing).

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::spec::{Shape, TunnelSpec};

/// Spacing of the nodes the built-in shapes lay down, m.
const NODE_STEP_M: f64 = 1.0;

/// Nodes (with radii) and whether they close into a circuit.
pub struct Nodes {
    /// Node positions, m.
    pub points: Vec<Point3<f64>>,
    /// Radius at each node, m.
    pub radii: Vec<f64>,
    /// Closed circuit.
    pub closed: bool,
}

/// A turtle walking in the horizontal plane: a list of (length, heading change) stretches of
/// constant curvature, with nodes every [`NODE_STEP_M`].
fn turtle(stretches: &[(f64, f64)]) -> Vec<Point3<f64>> {
    let mut pts = vec![Point3::origin()];
    let (mut x, mut y, mut heading) = (0.0f64, 0.0f64, 0.0f64);
    for &(len, turn) in stretches {
        let steps = (len / NODE_STEP_M).ceil().max(1.0) as usize;
        let ds = len / steps as f64;
        let dh = turn / steps as f64;
        for _ in 0..steps {
            // Midpoint heading: the chord of a constant-curvature step.
            let h = heading + dh / 2.0;
            x += ds * h.cos();
            y += ds * h.sin();
            heading += dh;
            pts.push(Point3::new(x, y, 0.0));
        }
    }
    pts
}

/// Alternating bends of `turn_rad` (first to the left) with straight leads of
/// `lead_fraction` of `length` at both ends.
fn alternating(length: f64, bends: usize, turn_rad: f64, lead_fraction: f64) -> Vec<Point3<f64>> {
    let lead = length * lead_fraction;
    let bend = (length - 2.0 * lead) / bends as f64;
    let mut stretches = vec![(lead, 0.0)];
    for i in 0..bends {
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        stretches.push((bend, sign * turn_rad));
    }
    stretches.push((lead, 0.0));
    turtle(&stretches)
}

/// Vertical separation of the two passes through the figure-eight's crossing, m.
pub fn eight_crossing_height_m(radius_m: f64, roughness: f64) -> f64 {
    (3.5 * radius_m).max(2.0 * radius_m * (1.0 + roughness) + 1.0)
}

fn eight(spec: &TunnelSpec) -> Vec<Point3<f64>> {
    const N: usize = 64;
    let h = eight_crossing_height_m(spec.radius_m, spec.roughness);
    let plan = |u: f64| (u.sin(), 0.5 * (2.0 * u).sin());
    // Plan-view length of the unit lemniscate of Gerono, to scale it to the lap length.
    let fine = 4096;
    let mut unit_len = 0.0;
    for k in 0..fine {
        let (a, b) = (
            plan(k as f64 / fine as f64 * std::f64::consts::TAU),
            plan((k + 1) as f64 / fine as f64 * std::f64::consts::TAU),
        );
        unit_len += ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    }
    let scale = spec.length_m / unit_len;
    (0..N)
        .map(|k| {
            let u = k as f64 / N as f64 * std::f64::consts::TAU;
            let (x, y) = plan(u);
            Point3::new(scale * x, scale * y, 0.5 * h * u.cos())
        })
        .collect()
}

fn random(spec: &TunnelSpec) -> Vec<Point3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0x7275_6e6e_656c_5f72);
    let turn_radius = (4.0 * spec.radius_m).max(10.0);
    let kappa_max = 1.0 / turn_radius;
    let heading_max = 80f64.to_radians();
    let steps = (spec.length_m / NODE_STEP_M).ceil().max(1.0) as usize;
    let ds = spec.length_m / steps as f64;
    let (mut kappa, mut heading, mut slope) = (0.0f64, 0.0f64, 0.0f64);
    let mut p = Point3::origin();
    let mut pts = vec![p];
    for _ in 0..steps {
        // Curvature and slope wander as bounded random walks.
        kappa = (kappa + rng.random_range(-0.25..=0.25) * kappa_max).clamp(-kappa_max, kappa_max);
        if heading.abs() > 0.75 * heading_max && kappa * heading > 0.0 {
            kappa = -kappa;
        }
        slope = (slope + rng.random_range(-0.01..=0.01)).clamp(-0.08, 0.08);
        heading = (heading + kappa * ds).clamp(-heading_max, heading_max);
        p += nalgebra::Vector3::new(heading.cos(), heading.sin(), slope) * ds;
        pts.push(p);
    }
    pts
}

/// The nodes of a built-in shape, or of a user node list.
pub fn nodes(spec: &TunnelSpec) -> Nodes {
    let turn = spec.turn_deg.to_radians();
    let len = spec.length_m;
    let (points, closed) = match &spec.shape {
        Shape::Straight => (turtle(&[(len, 0.0)]), false),
        Shape::Curve => (
            turtle(&[(len / 4.0, 0.0), (len / 2.0, turn), (len / 4.0, 0.0)]),
            false,
        ),
        Shape::S => (alternating(len, 2, turn, 1.0 / 8.0), false),
        Shape::DoubleS => (alternating(len, 4, turn, 1.0 / 10.0), false),
        Shape::TripleS => (alternating(len, 6, turn, 1.0 / 14.0), false),
        Shape::Eight => (eight(spec), true),
        Shape::Random => (random(spec), false),
        Shape::Nodes(list) => {
            let pts = list
                .nodes
                .iter()
                .map(|n| Point3::new(n.x, n.y, n.z))
                .collect();
            let radii = list
                .nodes
                .iter()
                .map(|n| n.radius_m.unwrap_or(spec.radius_m))
                .collect();
            return Nodes {
                points: pts,
                radii,
                closed: list.closed,
            };
        }
    };
    let radii = vec![spec.radius_m; points.len()];
    Nodes {
        points,
        radii,
        closed,
    }
}
