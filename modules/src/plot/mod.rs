//! PNG plots of the histogram sinks: mass-plane heatmaps with a colour bar, stacked 1D
//! distributions with a legend. The font, palettes and tick labels come from `hh4b-plot`.

mod heatmap;
mod stacked;

pub use heatmap::{Heatmap, heatmap};
pub use hh4b_plot::PlotError;
pub use stacked::{Stack, stacked};
