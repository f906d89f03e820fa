//! `fly --plot`: the tunnel's top view with the flown path coloured by speed
//! and the diameter of circle C drawn across it as a brush (as the paper's
//! rough-tunnel figure does), and the heading error against time below.

use super::error::{PlotError, Result};
use super::top_view::{PathPoint, TopView, draw_speed_path, draw_tunnel};
use crate::flight::Flight;
use crate::report::FlightReport;
use crate::row::Row;
use plotters::prelude::*;
use std::path::Path;

/// Pixels of the top view left and right of its plot area: two 15 px margins and the
/// 60 px y label area.
const TOP_VIEW_SIDES_PX: u32 = 2 * 15 + 60;
/// Pixels of the top view above and below its plot area: two 15 px margins, the 40 px x
/// label area and the caption (20 px font, about 25 px).
const TOP_VIEW_ABOVE_BELOW_PX: u32 = 2 * 15 + 40 + 25;

/// Widens the narrower of the x and y ranges about its centre so that a metre spans as
/// many pixels across as up on a plot area of `w_px` × `h_px`.
fn equal_scales(x: (f64, f64), y: (f64, f64), w_px: f64, h_px: f64) -> ((f64, f64), (f64, f64)) {
    let (dx, dy) = (x.1 - x.0, y.1 - y.0);
    let widen = |r: (f64, f64), span: f64| {
        let c = 0.5 * (r.0 + r.1);
        (c - 0.5 * span, c + 0.5 * span)
    };
    if dx / w_px > dy / h_px {
        (x, widen(y, dx / w_px * h_px))
    } else {
        (widen(x, dy / h_px * w_px), y)
    }
}

/// Writes the flight plot as SVG.
pub fn write_flight_svg(
    file: &Path,
    flight: &Flight,
    rows: &[Row],
    report: &FlightReport,
) -> Result<()> {
    let view = TopView::from_world(&flight.world, 0.5);
    let path: Vec<PathPoint> = rows
        .iter()
        .map(|r| PathPoint {
            x_m: r.position_m[0],
            y_m: r.position_m[1],
            speed_mps: r.speed_mps,
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = view
        .as_ref()
        .map_or((f64::MAX, f64::MIN, f64::MAX, f64::MIN), |v| {
            v.bounds(&path)
        });
    for p in &path {
        x0 = x0.min(p.x_m);
        x1 = x1.max(p.x_m);
        y0 = y0.min(p.y_m);
        y1 = y1.max(p.y_m);
    }
    if !(x0.is_finite() && x1 >= x0) {
        return Err(PlotError::Empty);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0).max(1.0);
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let width = 1200u32;
    let plot_w = f64::from(width - TOP_VIEW_SIDES_PX);
    let plot_h = ((y1 - y0) / (x1 - x0) * plot_w).clamp(250.0, 1400.0);
    let top_h = plot_h as u32 + TOP_VIEW_ABOVE_BELOW_PX;
    // A height clamped to its bounds gets one of the ranges widened instead.
    let ((x0, x1), (y0, y1)) = equal_scales(
        (x0, x1),
        (y0, y1),
        plot_w,
        f64::from(top_h - TOP_VIEW_ABOVE_BELOW_PX),
    );
    let bottom_h = 300u32;
    let root = SVGBackend::new(file, (width, top_h + bottom_h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (upper, lower) = root.split_vertically(top_h);

    let title = format!(
        "{} — {} — {:.1} m in {:.1} s, avg {:.2} m/s, {} collision(s)",
        report.scenario,
        report.yaw_estimator,
        report.distance_m,
        report.duration_s,
        report.avg_speed_mps,
        report.collisions
    );
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    // Circle C's diameter across the path, perpendicular to the motion.
    let brush = RGBColor(120, 160, 255).mix(0.35);
    for w in rows.windows(2).step_by(2) {
        let (a, b) = (&w[0], &w[1]);
        let (dx, dy) = (
            b.position_m[0] - a.position_m[0],
            b.position_m[1] - a.position_m[1],
        );
        let n = dx.hypot(dy);
        if !(n > 1e-6 && a.rc_m.is_finite()) {
            continue;
        }
        let (ux, uy) = (-dy / n, dx / n);
        let r = f64::from(a.rc_m);
        let (x, y) = (a.position_m[0], a.position_m[1]);
        chart.draw_series(LineSeries::new(
            [(x - ux * r, y - uy * r), (x + ux * r, y + uy * r)],
            brush.stroke_width(2),
        ))?;
    }
    if let Some(v) = &view {
        draw_tunnel(&mut chart, v)?;
    }
    let (vmin, vmax) = draw_speed_path(&mut chart, &path)?;
    if let Some((p, _)) = report.crash {
        chart.draw_series([Cross::new((p[0], p[1]), 8, RED.stroke_width(3))])?;
    }
    chart.draw_series([Text::new(
        format!("speed {vmin:.1} (blue) … {vmax:.1} m/s (red); light blue: diameter of C"),
        (x0 + pad * 0.2, y0 + pad * 0.3),
        ("sans-serif", 14).into_font(),
    )])?;

    let t_max = rows.last().map_or(1.0, |r| r.t_s).max(1.0);
    let e_max = rows
        .iter()
        .map(|r| r.psi_d_rad.abs())
        .filter(|v| v.is_finite())
        .fold(0.05f64, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&lower)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, -e_max..e_max)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("heading error ψd [rad]")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            rows.iter()
                .filter(|r| r.psi_d_rad.is_finite())
                .map(|r| (r.t_s, r.psi_d_rad)),
            RED.stroke_width(1),
        ))?
        .label("true ψd")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
    chart
        .draw_series(LineSeries::new(
            rows.iter()
                .filter(|r| r.psi_est_rad.is_finite())
                .map(|r| (r.t_s, f64::from(r.psi_est_rad))),
            BLUE.stroke_width(1),
        ))?
        .label("estimated ψd")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present().map_err(|source| PlotError::Write {
        path: file.to_path_buf(),
        source,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_metre_spans_as_many_pixels_across_as_up() {
        // A long straight tunnel on a short plot, and a tall one on a wide plot.
        for (x, y, w, h) in [
            ((0.0, 1200.0), (-3.0, 3.0), 1110.0, 250.0),
            ((0.0, 10.0), (-100.0, 100.0), 1110.0, 1400.0),
        ] {
            let ((x0, x1), (y0, y1)) = equal_scales(x, y, w, h);
            let (sx, sy) = (w / (x1 - x0), h / (y1 - y0));
            assert!((sx / sy - 1.0).abs() < 1e-12, "{sx} px/m across, {sy} up");
            assert!(
                x0 <= x.0 && x1 >= x.1 && y0 <= y.0 && y1 >= y.1,
                "nothing cut off"
            );
            assert!(
                (0.5 * (y0 + y1) - 0.5 * (y.0 + y.1)).abs() < 1e-9,
                "centred"
            );
        }
    }
}
