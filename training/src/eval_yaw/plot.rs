//! The evaluation's chart: ground truth, roll, pitch, lateral offset and both
//! estimates against time (SVG).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{EvalReport, EvalRow};

/// The chart could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write plot {}: {message}", path.display())]
pub struct PlotError {
    /// The SVG file.
    pub path: PathBuf,
    /// What plotters said.
    pub message: String,
}

/// A plotted series: label, colour and the value it takes from a row.
type Series = (&'static str, RGBColor, fn(&EvalRow) -> f64);

/// Draws `rows` and the headline figures of `report` into the SVG `path`.
pub fn plot(path: &Path, rows: &[EvalRow], report: &EvalReport) -> Result<(), PlotError> {
    draw(path, rows, report).map_err(|e| PlotError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

fn draw(
    path: &Path,
    rows: &[EvalRow],
    report: &EvalReport,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "yaw estimates along {} — CNN rmse {:.2}°, geometric rmse {:.2}°",
                report.tunnel, report.cnn.rmse_deg, report.geometric.rmse_deg
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, -45.0..45.0)?;
    chart
        .configure_mesh()
        .x_desc("time (fraction of the run)")
        .y_desc("degrees (lateral: m × 10)")
        .draw()?;
    let series: [Series; 6] = [
        ("ψd truth", RED, |r| r.truth_rad.to_degrees()),
        ("roll", RGBColor(0, 150, 0), |r| r.roll_rad.to_degrees()),
        ("pitch", RGBColor(120, 200, 120), |r| {
            r.pitch_rad.to_degrees()
        }),
        ("lateral y ×10", RGBColor(0, 180, 200), |r| {
            r.lateral_m * 10.0
        }),
        ("CNN", BLUE, |r| r.cnn_rad.to_degrees()),
        ("geometric", RGBColor(230, 140, 0), |r| {
            r.geometric_rad.to_degrees()
        }),
    ];
    for (label, colour, f) in series {
        chart
            .draw_series(LineSeries::new(
                rows.iter()
                    .filter(|r| f(r).is_finite())
                    .map(|r| (r.u, f(r))),
                colour.stroke_width(1),
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()?;
    Ok(())
}
