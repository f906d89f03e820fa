//! A recording drawn as SVG, the way a Foxglove layout shows it: the
//! stabilised cross-section of one frame (both LiDARs' returns in the tunnel
//! frame's y–z plane) with circle C, ψd from each estimator against time,
//! and the command against time.

use crate::RecordError;
use crate::read::Recording;
use plotters::prelude::*;
use std::path::Path;
use tunnel_executive::tap::StepKind;
use tunnel_ipc::{LidarSample, TelemetrySample};

impl From<DrawingAreaErrorKind<std::io::Error>> for RecordError {
    fn from(e: DrawingAreaErrorKind<std::io::Error>) -> Self {
        RecordError::Format(format!("plot: {e}"))
    }
}

/// A curve: its name, its points (time s, value) and its colour.
type Curve<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// One frame: its telemetry and the newest sweep of each LiDAR then.
struct Shown {
    telemetry: TelemetrySample,
    sweeps: Vec<LidarSample>,
}

/// Draws `rec` into `file`: the section of the frame in the middle of the
/// recording above, ψd and the command against time below.
pub fn write_recording_svg(file: &Path, rec: &Recording) -> Result<(), RecordError> {
    let frames: Vec<TelemetrySample> = rec.steps.iter().filter_map(|s| s.telemetry).collect();
    let (Some(first), Some(shown)) = (frames.first(), middle_frame(rec)) else {
        return Err(RecordError::Format(
            "plot: the recording has no frame".into(),
        ));
    };
    let t0 = first.stamp_ns;
    let t = |x: &TelemetrySample| x.stamp_ns.saturating_sub(t0) as f64 * 1e-9;
    let root = SVGBackend::new(file, (1200, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (upper, lower) = root.split_vertically(480);
    let (left, right) = upper.split_horizontally(480);
    draw_section(&left, &shown, t(&shown.telemetry))?;
    let psi = |f: fn(&TelemetrySample) -> f32| frames.iter().map(move |x| (t(x), f64::from(f(x))));
    draw_series(
        &right,
        "ψd [rad] (the heading error the yaw rate turns to zero)",
        &[
            ("flown", psi(|x| x.psi_d_rad).collect(), RED),
            ("CNN", psi(|x| x.psi_cnn_rad).collect(), BLUE),
            ("geometric", psi(|x| x.psi_geometric_rad).collect(), GREEN),
        ],
    )?;
    draw_series(
        &lower,
        "command",
        &[
            ("vx [m/s]", psi(|x| x.vx_mps).collect(), RED),
            ("vy [m/s]", psi(|x| x.vy_mps).collect(), BLUE),
            ("vz [m/s]", psi(|x| x.vz_mps).collect(), GREEN),
            (
                "yaw rate [rad/s]",
                psi(|x| x.yaw_rate_radps).collect(),
                MAGENTA,
            ),
            ("rc [m]", psi(|x| x.radius_m).collect(), BLACK),
        ],
    )?;
    root.present()?;
    Ok(())
}

/// The frame halfway through the recording, with the sweeps it held.
fn middle_frame(rec: &Recording) -> Option<Shown> {
    let n = rec.frames();
    let mut newest: [Option<LidarSample>; 2] = [None, None];
    let mut k = 0;
    for step in &rec.steps {
        for (m, s) in &step.sweeps {
            newest[m.index()] = Some(*s);
        }
        if step.tap.kind != StepKind::Frame {
            continue;
        }
        k += 1;
        if k >= n / 2 {
            return Some(Shown {
                telemetry: step.telemetry?,
                sweeps: newest.iter().flatten().copied().collect(),
            });
        }
    }
    None
}

/// Every return of `s` in the section plane of the frame: body point,
/// levelled by roll and pitch, turned by ψd into the tunnel frame (y, z).
fn section_points(s: &LidarSample, t: &TelemetrySample) -> Vec<(f64, f64)> {
    let g = &s.scan.geometry;
    let (roll, pitch) = (f64::from(t.roll_rad), f64::from(t.pitch_rad));
    let psi = f64::from(t.psi_d_rad);
    let psi = if psi.is_finite() { psi } else { 0.0 };
    s.scan
        .ranges()
        .iter()
        .enumerate()
        .filter(|(_, r)| g.is_return(**r))
        .map(|(i, r)| {
            let d = g.beam_direction(i);
            let p: [f64; 3] = core::array::from_fn(|k| g.mount_offset_m[k] + f64::from(*r) * d[k]);
            // Rx(φ), then Ry(θ): the stabilised frame.
            let (y1, z1) = (
                roll.cos() * p[1] - roll.sin() * p[2],
                roll.sin() * p[1] + roll.cos() * p[2],
            );
            let (x2, z2) = (
                pitch.cos() * p[0] + pitch.sin() * z1,
                -pitch.sin() * p[0] + pitch.cos() * z1,
            );
            (psi.sin() * x2 + psi.cos() * y1, z2)
        })
        .collect()
}

fn draw_section(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    shown: &Shown,
    at_s: f64,
) -> Result<(), RecordError> {
    let t = &shown.telemetry;
    let points: Vec<(f64, f64)> = shown
        .sweeps
        .iter()
        .flat_map(|s| section_points(s, t))
        .collect();
    let reach = points
        .iter()
        .map(|(y, z)| y.abs().max(z.abs()))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max)
        .min(15.0)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("section and circle C at {at_s:.2} s (frame {})", t.seq),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(-reach..reach, -reach..reach)?;
    chart
        .configure_mesh()
        .x_desc("y [m]")
        .y_desc("z [m]")
        .draw()?;
    chart.draw_series(points.iter().map(|p| Circle::new(*p, 1, BLUE.filled())))?;
    let (yc, zc, rc) = (
        f64::from(t.centre_y_m),
        f64::from(t.centre_z_m),
        f64::from(t.radius_m),
    );
    if rc.is_finite() {
        let ring = (0..=72).map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 72.0;
            (yc + rc * a.cos(), zc + rc * a.sin())
        });
        chart.draw_series(LineSeries::new(ring, RED.stroke_width(2)))?;
        chart.draw_series([Cross::new((yc, zc), 5, RED)])?;
    }
    chart.draw_series([Cross::new((0.0, 0.0), 6, BLACK.stroke_width(2))])?;
    Ok(())
}

/// Curves against time, with a legend.
fn draw_series(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    title: &str,
    curves: &[Curve<'_>],
) -> Result<(), RecordError> {
    let finite = || {
        curves
            .iter()
            .flat_map(|c| c.1.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let t_max = finite().map(|p| p.0).fold(0.1f64, f64::max);
    let (lo, hi) = finite().fold((0.0f64, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let pad = 0.05 * (hi - lo).max(0.1);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))?;
    chart.configure_mesh().x_desc("time [s]").draw()?;
    // The first curve underneath, wider: the others may lie on it.
    for (i, (name, points, colour)) in curves.iter().enumerate() {
        let colour = *colour;
        chart
            .draw_series(LineSeries::new(
                points.iter().copied().filter(|p| p.1.is_finite()),
                colour.stroke_width(if i == 0 { 3 } else { 1 }),
            ))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
