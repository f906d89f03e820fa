//! The training curves' chart: training and validation loss (log scale)
//! against epoch, from the rows of [`crate::train::TrainReport`] (SVG).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::train::EpochRow;

/// The chart could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct CurvesError {
    /// The SVG file.
    pub path: PathBuf,
    /// What plotters said.
    pub message: String,
}

/// A plotted series: label, colour and the value it takes from a row.
type Series = (&'static str, RGBColor, fn(&EpochRow) -> f64);

/// Draws the loss curves of `rows` into the SVG `path`.
pub fn plot_curves(path: &Path, rows: &[EpochRow]) -> Result<(), CurvesError> {
    draw(path, rows).map_err(|e| CurvesError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

fn draw(path: &Path, rows: &[EpochRow]) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let (lo, hi) = rows
        .iter()
        .flat_map(|r| [r.train_loss, r.val_loss])
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if lo.is_finite() {
        (lo * 0.8, hi * 1.25)
    } else {
        (1e-4, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption("yaw CNN training (MSE, normalised ψd)", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(1usize..rows.len().max(2), (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("loss")
        .draw()?;
    let series: [Series; 2] = [
        ("train", BLUE, |r| r.train_loss),
        ("validation", RED, |r| r.val_loss),
    ];
    for (name, color, pick) in series {
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.epoch, pick(r))),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
