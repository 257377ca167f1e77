//! The paper's uncertainty-scheme study (Supplementary Material, "Determination of uncertainty
//! schemes"): HH → 4b is calibrated with ZZ → 4b, and the signal and background uncertainties
//! of the κλ scan come from a fit of ZZ + QCD on the (m_h1, m_h2) plane.
//!
//! The ZZ shape is a 2D DCB centred on the diagonal with its axes along and across it, the
//! QCD shape the paper's smooth background function made symmetric; both live on
//! [70, 170]² GeV² with the (m_Z, m_H), (m_H, m_Z) and (m_H, m_H) regions masked. Poisson toys
//! around the expected yields are fitted by an unbinned extended maximum likelihood with the
//! shapes fixed and the two yields floating; the spreads of the fitted ZZ yield in an ellipse
//! around (m_Z, m_Z) and of the QCD yield in the HH ellipse are the relative uncertainties
//! (the paper: 18.8 % and 6.4 %). docs/STATISTICS.md lists every assumed shape parameter.
//! The yields and shapes are given in the study file, or fitted to a job's events first
//! ([`fit_zz_shape`], [`fit_qcd_shape`]).

mod fit;
mod shape_fit;
mod shapes;
mod study;

pub use fit::{YieldFit, fit_yields};
pub use shape_fit::{
    FittedShape, MIN_EVENTS, MassPoint, QCD_PARAMETERS, ZZ_PARAMETERS, fit_qcd_shape, fit_zz_shape,
};
pub use shapes::{CELLS_PER_GEV, Ellipse, Integrals, Region, ZzShape, integrate};
pub use study::{
    CountedIn, DEFAULT_ZZ_START, NtupleSelection, PreparedStudy, Spread, StudyResult, ToySettings,
    UncertaintyStudy, Windows, Yields,
};
