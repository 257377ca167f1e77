//! Numerical core of the per-event (m_h1, m_h2) estimation of the jet-free HH→4b analysis
//! (paper, Supplementary Material: "Best-fit mass point determination", "Model ensembling
//! strategy", "Mass window definition").
//!
//! The flow for one event: 136 classifier scores → [`Grid`] → [`fit`] (or [`Grid::max_bin`]) →
//! per-model [`MassFit`]s → [`ensemble_mass`] → [`Correction::apply`]. Nothing here panics or
//! returns NaN on bad input; problems are reported as a [`FitStatus`] or an error.

mod correction;
mod dcb;
mod ensemble;
mod exp_ln;
mod fit;
mod grid;
mod lm;
mod model;

pub use correction::{Correction, CorrectionBinning, CorrectionBuilder, CorrectionError};
pub use dcb::{Tails, double_sided_crystal_ball};
pub use ensemble::{discriminant, ensemble_discriminant, ensemble_mass};
pub use fit::{FitConfig, FitStatus, MassFit, fit, fit_scores};
pub use grid::{
    CELL_WIDTH, GRID_SIZE, Grid, GridError, MASS_MAX, MASS_MIN, N_CELLS, N_MASS_CLASSES,
    N_SCORES_WITH_BACKGROUNDS, cell_centre, cell_index,
};
pub use lm::LmConfig;
pub use model::{Background, Peak};
