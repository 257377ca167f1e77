//! The embedded font: registered once with plotters' ab_glyph renderer under [`FAMILY`].

use crate::PlotError;
use plotters::style::{FontStyle, register_font};
use std::sync::OnceLock;

/// The font family the plots name.
pub const FAMILY: &str = "sans-serif";

/// Registers DejaVu Sans (from the `dejavu` crate: compiled in, no system fonts needed) the
/// first time a plot is drawn.
pub fn ensure() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), PlotError>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| PlotError("the embedded DejaVu Sans font could not be read".into()))
        })
        .clone()
}
