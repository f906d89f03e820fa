//! Top view (x–y plane) of a tunnel: its axis, its walls cut at the height of the axis (as in
//! the paper's figures), and optionally a flown path coloured by speed.

use std::path::Path;

use super::error::{PlotError, Result};
use nalgebra::Vector3;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use tunnel_sim::tunnel::left_unit;
use tunnel_sim::world::World;

/// The tunnel as seen from above, m.
#[derive(Debug, Clone, PartialEq)]
pub struct TopView {
    /// Axis points (x, y).
    pub axis: Vec<(f64, f64)>,
    /// Wall to the left of the axis, cut at axis height; `None` where no wall was found.
    pub left_wall: Vec<Option<(f64, f64)>>,
    /// Wall to the right of the axis, cut at axis height.
    pub right_wall: Vec<Option<(f64, f64)>>,
    /// Whether the axis is a closed circuit.
    pub closed: bool,
}

/// One point of a flown path, m and m/s.
#[allow(
    dead_code,
    reason = "constructed by `fly --plot`, which is not wired yet"
)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// East-ish position, m.
    pub x_m: f64,
    /// North-ish position, m.
    pub y_m: f64,
    /// Speed there, m/s.
    pub speed_mps: f64,
}

impl TopView {
    /// Samples the axis every `step_m` and finds the walls by casting horizontal rays from
    /// the axis to the left and right (so rough walls show as they are), at the midpoints
    /// of `step_m` intervals. `None` when the world has no axis.
    pub fn from_world(world: &World, step_m: f64) -> Option<TopView> {
        let axis = world.axis()?;
        let n = (axis.length_m() / step_m.max(0.01)).ceil() as usize;
        let mut view = TopView {
            axis: Vec::with_capacity(n + 1),
            left_wall: Vec::with_capacity(n + 1),
            right_wall: Vec::with_capacity(n + 1),
            closed: axis.is_closed(),
        };
        for k in 0..n {
            let a = axis.at((k as f64 + 0.5) * axis.length_m() / n as f64);
            let left: Vector3<f64> = left_unit(&a.tangent);
            let wall = |dir: Vector3<f64>| {
                world.cast_ray(&a.position, &dir, 100.0).map(|d| {
                    let p = a.position + dir * d;
                    (p.x, p.y)
                })
            };
            view.axis.push((a.position.x, a.position.y));
            view.left_wall.push(wall(left));
            view.right_wall.push(wall(-left));
        }
        Some(view)
    }

    /// Bounding box `(x_min, x_max, y_min, y_max)` of the axis, the walls and `path`, m.
    pub fn bounds(&self, path: &[PathPoint]) -> (f64, f64, f64, f64) {
        let pts = self
            .axis
            .iter()
            .copied()
            .chain(self.left_wall.iter().flatten().copied())
            .chain(self.right_wall.iter().flatten().copied())
            .chain(path.iter().map(|p| (p.x_m, p.y_m)));
        pts.fold(
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
            |(x0, x1, y0, y1), (x, y)| (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
        )
    }
}

/// Colour for `speed` on a blue (at `min`) → green → red (at `max`) scale.
pub fn speed_colour(speed: f64, min: f64, max: f64) -> RGBColor {
    let u = if max > min {
        ((speed - min) / (max - min)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let (r, g, b) = hsl_to_rgb(0.66 * (1.0 - u), 0.9, 0.45);
    RGBColor(r, g, b)
}

fn hsl_to_rgb(h: f64, s: f64, l: f64) -> (u8, u8, u8) {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let to = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    (to(r), to(g), to(b))
}

/// Runs of consecutive `Some` points, for drawing a wall with gaps.
fn runs(points: &[Option<(f64, f64)>]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for p in points {
        match (p, out.last_mut()) {
            (Some(p), Some(run)) => run.push(*p),
            (None, Some(run)) if !run.is_empty() => out.push(Vec::new()),
            _ => {}
        }
    }
    out.retain(|r| r.len() > 1);
    out
}

/// The chart type of the top views: an SVG with metre coordinates on both axes.
pub type TopChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws `path` coloured by speed (blue slow … red fast); returns the
/// speed range (min, max) in m/s the colours span.
pub fn draw_speed_path(chart: &mut TopChart<'_, '_>, path: &[PathPoint]) -> Result<(f64, f64)> {
    let (vmin, vmax) = path.iter().fold((f64::MAX, f64::MIN), |(a, b), p| {
        (a.min(p.speed_mps), b.max(p.speed_mps))
    });
    for w in path.windows(2) {
        let c = speed_colour(0.5 * (w[0].speed_mps + w[1].speed_mps), vmin, vmax);
        chart.draw_series(LineSeries::new(
            [(w[0].x_m, w[0].y_m), (w[1].x_m, w[1].y_m)],
            c.stroke_width(3),
        ))?;
    }
    Ok((vmin, vmax))
}

/// Draws the tunnel into a top-view chart: walls in black (closed on a circuit), the axis
/// dashed grey.
pub fn draw_tunnel(chart: &mut TopChart<'_, '_>, view: &TopView) -> Result<()> {
    for wall in [&view.left_wall, &view.right_wall] {
        let mut pts = wall.clone();
        if view.closed
            && let Some(first) = pts.first().copied()
        {
            pts.push(first);
        }
        for run in runs(&pts) {
            chart.draw_series(LineSeries::new(run, BLACK.stroke_width(2)))?;
        }
    }
    let grey = RGBColor(150, 150, 150);
    let axis: Vec<_> = view.axis.iter().step_by(4).copied().collect();
    for pair in axis.chunks(2) {
        if pair.len() == 2 {
            chart.draw_series(LineSeries::new(pair.to_vec(), grey.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// Writes an SVG top view: walls in black, axis dashed grey, and `path` (if any) coloured by
/// speed with a colour bar. Equal scale on both axes.
pub fn write_top_view_svg(
    file: &Path,
    view: &TopView,
    path: &[PathPoint],
    title: &str,
) -> Result<()> {
    let (x0, x1, y0, y1) = view.bounds(path);
    if !(x0.is_finite() && x1 > x0 - 1e-9) {
        return Err(PlotError::Empty);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0).max(1.0);
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let width = 1200u32;
    let plot_h = ((y1 - y0) / (x1 - x0) * f64::from(width - 120)).clamp(200.0, 1600.0);
    let height = plot_h as u32 + 140;
    let root = SVGBackend::new(file, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    draw_tunnel(&mut chart, view)?;
    if path.len() > 1 {
        let (vmin, vmax) = draw_speed_path(&mut chart, path)?;
        // Colour bar along the bottom edge.
        let bar = root.margin(0, 10, 40, 40);
        let (bw, bh) = bar.dim_in_pixel();
        let n = 50;
        let x_of = |i: u32| {
            (f64::from(bw) * 0.25 + f64::from(bw) * 0.5 * f64::from(i) / f64::from(n)) as i32
        };
        let y = bh as i32 - 22;
        for i in 0..n {
            let c = speed_colour(
                vmin + (vmax - vmin) * f64::from(i) / f64::from(n),
                vmin,
                vmax,
            );
            bar.draw(&Rectangle::new(
                [(x_of(i), y), (x_of(i + 1), y + 12)],
                c.filled(),
            ))?;
        }
        let style = ("sans-serif", 14).into_font().color(&BLACK);
        bar.draw(&Text::new(
            format!("{vmin:.1} m/s"),
            (x_of(0) - 70, y),
            style.clone(),
        ))?;
        bar.draw(&Text::new(
            format!("{vmax:.1} m/s"),
            (x_of(n) + 8, y),
            style,
        ))?;
    }
    root.present().map_err(|source| PlotError::Write {
        path: file.to_path_buf(),
        source,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_sim::tunnel::{Shape, TunnelSpec, generate};

    #[test]
    fn top_view_follows_the_walls_and_draws_a_speed_coloured_path() {
        let mut spec = TunnelSpec::new(Shape::Curve);
        spec.length_m = 40.0;
        spec.ring_step_m = 0.5;
        spec.segments = 24;
        let tunnel = generate(&spec).unwrap();
        let world = World::from_tunnel(&tunnel).unwrap();
        let view = TopView::from_world(&world, 1.0).unwrap();
        // Walls at the axis height lie about one radius to each side of the axis.
        for ((a, l), r) in view
            .axis
            .iter()
            .zip(&view.left_wall)
            .zip(&view.right_wall)
            .skip(2)
            .take(30)
        {
            let (l, r) = (l.unwrap(), r.unwrap());
            let dl = (l.0 - a.0).hypot(l.1 - a.1);
            let dr = (r.0 - a.0).hypot(r.1 - a.1);
            assert!(
                (dl - 2.0).abs() < 0.05 && (dr - 2.0).abs() < 0.05,
                "{dl} {dr}"
            );
        }
        assert!(TopView::from_world(&World::new(&tunnel.mesh, None).unwrap(), 1.0).is_none());
        let path: Vec<PathPoint> = view
            .axis
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| PathPoint {
                x_m: x,
                y_m: y + 0.3,
                speed_mps: 1.0 + i as f64 * 0.05,
            })
            .collect();
        let file = std::env::temp_dir().join(format!("tunnel-top-view-{}.svg", std::process::id()));
        write_top_view_svg(&file, &view, &path, "curve").unwrap();
        let svg = std::fs::read_to_string(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("x [m]") && svg.contains("m/s"));
        let slow = speed_colour(1.0, 1.0, 3.0);
        let fast = speed_colour(3.0, 1.0, 3.0);
        assert!(
            slow.2 > slow.0 && fast.0 > fast.2,
            "blue for slow, red for fast"
        );
    }
}
