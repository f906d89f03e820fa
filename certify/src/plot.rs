//! `--plot FILE.svg`: the latency percentile distributions as HdrHistogram's
//! usual percentile chart — x is the percentile on a log-scaled tail axis
//! (x = 1/(1 − q): 0 %, 90 %, 99 %, 99.9 %, ...), y the value in µs (log).

use super::error::{CertifyError, Result};
use plotters::prelude::*;
use std::path::Path;
use tunnel_timing::LatencyHistogram;

/// One curve of the chart.
pub struct Curve<'a> {
    /// Legend.
    pub label: String,
    /// Values, ns.
    pub histogram: &'a LatencyHistogram,
}

/// The (x = 1/(1−q), value µs) points of a histogram's percentile
/// distribution (5 ticks per half distance, as HdrHistogram prints it);
/// the last point (q = 1) is placed at `x_max`.
pub fn percentile_points(h: &LatencyHistogram, x_max: f64) -> Vec<(f64, f64)> {
    if h.count() == 0 {
        return Vec::new();
    }
    let mut pts: Vec<(f64, f64)> = h
        .histogram()
        .iter_quantiles(5)
        .map(|v| {
            let q = v.quantile_iterated_to();
            let x = if q >= 1.0 {
                x_max
            } else {
                (1.0 / (1.0 - q)).min(x_max)
            };
            (x, (v.value_iterated_to() as f64 / 1e3).max(0.1))
        })
        .collect();
    pts.push((x_max, (h.max_ns() as f64 / 1e3).max(0.1)));
    pts
}

fn percentile_label(x: f64) -> String {
    if x <= 1.0 {
        return "0%".into();
    }
    let p = 100.0 * (1.0 - 1.0 / x);
    let digits = (x.log10().round() as i32 - 2).max(0) as usize;
    format!("{p:.digits$}%")
}

/// Writes the percentile chart of `curves` to `file`.
pub fn write_percentile_svg(file: &Path, title: &str, curves: &[Curve<'_>]) -> Result<()> {
    let n_max = curves
        .iter()
        .map(|c| c.histogram.count())
        .max()
        .unwrap_or(1)
        .max(10);
    let x_max = 10f64.powi((n_max as f64).log10().ceil() as i32);
    let y_max = curves
        .iter()
        .map(|c| c.histogram.max_ns() as f64 / 1e3)
        .fold(10.0, f64::max)
        * 2.0;
    let y_min = curves
        .iter()
        .filter(|c| c.histogram.count() > 0)
        .map(|c| (c.histogram.value_at_quantile_ns(0.0) as f64 / 1e3).max(0.1))
        .fold(y_max, f64::min)
        .clamp(0.1, 1.0);
    let root = SVGBackend::new(file, (1100, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((1f64..x_max).log_scale(), (y_min..y_max).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency [µs]")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| format!("{y}"))
        .draw()?;
    let colours = [&BLUE, &RED, &GREEN, &MAGENTA, &CYAN, &BLACK, &YELLOW];
    for (i, c) in curves.iter().enumerate() {
        let colour = colours[i % colours.len()];
        let pts = percentile_points(c.histogram, x_max);
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
            .label(c.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present().map_err(|source| CertifyError::PlotWrite {
        path: file.to_path_buf(),
        source,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_timing::HistogramBounds;

    #[test]
    fn points_are_monotone_and_end_at_the_max() {
        let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        for i in 1..=10_000u64 {
            h.record(i * 100);
        }
        let pts = percentile_points(&h, 1e5);
        assert!(pts.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
        let last = pts.last().unwrap();
        assert_eq!(last.0, 1e5);
        assert!((last.1 - 1000.0).abs() < 1.0, "{last:?}");
        assert_eq!(percentile_label(1.0), "0%");
        assert_eq!(percentile_label(100.0), "99%");
        assert_eq!(percentile_label(1000.0), "99.9%");
    }
}
