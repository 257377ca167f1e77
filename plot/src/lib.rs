//! PNG plots for hh4b, drawn with plotters: the embedded font, the colour palettes, short tick
//! labels, and line charts with bands on linear or log axes (ROC curves, working-point and κλ
//! scans). The histogram plots (mass-plane heatmaps, stacked distributions) live with the
//! histogram sinks in `hh4b-modules` and draw with these pieces.
//!
//! Text uses an embedded font (DejaVu Sans), so plots render the same on a machine without
//! system fonts.

pub mod font;
pub mod format;
mod lines;
pub mod palette;

pub use lines::{Axis, Band, LineChart, Marker, Series, line_chart};
/// plotters itself, so that crates drawing their own charts use the same version.
pub use plotters;

/// Why a plot could not be drawn or written.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotError(pub String);

impl std::fmt::Display for PlotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "plot: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

/// Converts any drawing error into a [`PlotError`].
pub fn plot_err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}
