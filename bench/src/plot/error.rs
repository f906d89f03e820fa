//! Why a plot could not be drawn or written.

use plotters::prelude::DrawingAreaErrorKind;
use std::path::PathBuf;

/// Why a plot could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There is no finite extent to plot (no tunnel, no path).
    #[error("nothing to plot")]
    Empty,
    /// Drawing into the SVG backend failed.
    #[error(transparent)]
    Draw(#[from] DrawingAreaErrorKind<std::io::Error>),
    /// The finished plot could not be written to its file.
    #[error("cannot write plot {path}")]
    Write {
        /// The plot file.
        path: PathBuf,
        /// Why it could not be written.
        #[source]
        source: DrawingAreaErrorKind<std::io::Error>,
    },
}

/// The result of drawing.
pub type Result<T> = std::result::Result<T, PlotError>;
