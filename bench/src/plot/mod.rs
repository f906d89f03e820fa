//! Plots written as SVG with plotters' SVG backend.
//!
//! Text (titles, axis labels, tick numbers) goes into the SVG as `<text>` elements that the
//! viewer renders with its own fonts; plotters is built without its `ttf` and `ab_glyph`
//! features, so no system font library (fontconfig, freetype) and no font file is needed.
//! Label sizes are estimated by plotters' built-in approximation, which only affects layout.

pub mod error;
pub mod flight;
pub mod top_view;

pub use error::PlotError;
pub use top_view::{
    PathPoint, TopChart, TopView, draw_speed_path, draw_tunnel, speed_colour, write_top_view_svg,
};
