//! b-tagging: the SophonAK4 tagger on AK4 jets (inputs built as MODELS.md describes).

pub mod features;
pub mod sophon_ak4;

pub use sophon_ak4::{SophonAK4, SophonAK4Params, flavour_scores};
