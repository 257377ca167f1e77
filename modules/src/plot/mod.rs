//! PNG plots of the histogram sinks, drawn with plotters: mass-plane heatmaps with a colour
//! bar, stacked 1D distributions with a legend. Text uses an embedded font (DejaVu Sans), so
//! plots render the same on a machine without system fonts.

mod font;
mod format;
mod heatmap;
mod palette;
mod stacked;

pub use heatmap::{Heatmap, heatmap};
pub use stacked::{Stack, stacked};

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
fn plot_err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}
