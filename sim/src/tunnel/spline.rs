//! Centripetal Catmull-Rom spline through nodes, resampled by arc length.

use nalgebra::Point3;

/// Points of the spline between each pair of nodes before resampling.
const PER_SPAN: usize = 24;

fn knot(t: f64, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    // Centripetal parametrisation (alpha = 0.5): no cusps or self-loops within a span.
    t + (b - a).norm().sqrt().max(1e-9)
}

fn lerp(a: &Point3<f64>, b: &Point3<f64>, ta: f64, tb: f64, t: f64) -> Point3<f64> {
    let w = (t - ta) / (tb - ta);
    a + (b - a) * w
}

fn span(p: [&Point3<f64>; 4], u: f64) -> Point3<f64> {
    let t0 = 0.0;
    let t1 = knot(t0, p[0], p[1]);
    let t2 = knot(t1, p[1], p[2]);
    let t3 = knot(t2, p[2], p[3]);
    let t = t1 + (t2 - t1) * u;
    let a1 = lerp(p[0], p[1], t0, t1, t);
    let a2 = lerp(p[1], p[2], t1, t2, t);
    let a3 = lerp(p[2], p[3], t2, t3, t);
    let b1 = lerp(&a1, &a2, t0, t2, t);
    let b2 = lerp(&a2, &a3, t1, t3, t);
    lerp(&b1, &b2, t1, t2, t)
}

/// A dense polyline of the spline through `nodes` (with per-node `radii`), and the radius
/// at each point (linear between nodes). Open curves are extended at both ends by reflecting
/// the neighbouring node; closed curves wrap. Needs ≥ 2 nodes.
pub fn dense(nodes: &[Point3<f64>], radii: &[f64], closed: bool) -> Vec<(Point3<f64>, f64)> {
    let n = nodes.len();
    let get = |i: isize| -> Point3<f64> {
        if closed {
            nodes[i.rem_euclid(n as isize) as usize]
        } else if i < 0 {
            nodes[0] + (nodes[0] - nodes[1])
        } else if i as usize >= n {
            nodes[n - 1] + (nodes[n - 1] - nodes[n - 2])
        } else {
            nodes[i as usize]
        }
    };
    let spans = if closed { n } else { n - 1 };
    let mut out = Vec::with_capacity(spans * PER_SPAN + 1);
    for k in 0..spans {
        let i = k as isize;
        let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
        let (r1, r2) = (radii[k], radii[(k + 1) % n]);
        for j in 0..PER_SPAN {
            let u = j as f64 / PER_SPAN as f64;
            out.push((span([&p0, &p1, &p2, &p3], u), r1 + (r2 - r1) * u));
        }
    }
    if !closed {
        out.push((nodes[n - 1], radii[n - 1]));
    }
    out
}

/// Resamples a polyline at equal arc-length steps of about `step_m` (exactly `step_m` on an
/// open curve, whose last sample is its end point, so its last step is 0.5–1.5 × `step_m`; `length / round(length / step_m)` on a
/// closed one, whose closing segment is implied).
pub fn resample(poly: &[(Point3<f64>, f64)], closed: bool, step_m: f64) -> Vec<(Point3<f64>, f64)> {
    let mut pts: Vec<(Point3<f64>, f64)> = poly.to_vec();
    if closed {
        pts.push(poly[0]);
    }
    let mut cum = Vec::with_capacity(pts.len());
    let mut s = 0.0;
    cum.push(0.0);
    for w in pts.windows(2) {
        s += (w[1].0 - w[0].0).norm();
        cum.push(s);
    }
    let total = s;
    let (count, step) = if closed {
        let n = (total / step_m).round().max(3.0) as usize;
        (n, total / n as f64)
    } else {
        ((total / step_m).floor() as usize + 1, step_m)
    };
    let mut out = Vec::with_capacity(count + 1);
    let mut seg = 0;
    for k in 0..count {
        let target = k as f64 * step;
        while seg + 2 < cum.len() && cum[seg + 1] < target {
            seg += 1;
        }
        let len = cum[seg + 1] - cum[seg];
        let u = if len > 0.0 {
            ((target - cum[seg]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, b) = (pts[seg], pts[seg + 1]);
        out.push((a.0 + (b.0 - a.0) * u, a.1 + (b.1 - a.1) * u));
    }
    // An open curve ends on its last node: a remainder under half a step replaces the last
    // sample (no sliver segment with a noisy tangent), a longer one adds a sample; none
    // (the length a whole number of steps, to rounding) means the last sample is the end.
    if !closed && let Some(last) = pts.last() {
        let remainder = total - (count - 1) as f64 * step;
        if remainder > 1e-9 {
            if remainder < 0.5 * step && out.len() > 1 {
                out.pop();
            }
            out.push(*last);
        } else if out.len() < 2 {
            out.push(*last);
        }
    }
    out
}
