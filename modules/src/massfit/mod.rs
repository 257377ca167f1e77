//! Per-event (m̂1, m̂2) modules over the `hh4b_massfit` library: the fit, the ensemble, the
//! diagonal correction (derive and apply), and the stand-alone `fit-masses` job.

mod correction_apply;
mod correction_derive;
mod fit_settings;
mod mass_ensemble;
mod mass_fit;
pub mod scores;

pub use correction_apply::{DiagonalCorrection, DiagonalCorrectionParams};
pub use correction_derive::{DiagonalCorrectionDerive, DiagonalCorrectionDeriveParams};
pub use fit_settings::FitSettings;
pub use mass_ensemble::{MassEnsemble, MassEnsembleParams};
pub use mass_fit::{MISSING_SCORES, MassFit, MassFitParams, status_name};
