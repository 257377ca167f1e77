//! b-tagging: the SophonAK4 tagger on AK4 jets (inputs built as MODELS.md describes), and the
//! working points of a tagger from hadron-flavour truth.

pub mod features;
pub mod sophon_ak4;
pub mod working_points;

pub use sophon_ak4::{SophonAK4, SophonAK4Params, flavour_scores};
pub use working_points::{BTagWorkingPoints, BTagWorkingPointsParams};
