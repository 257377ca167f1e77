//! Statistics of the jet-free HH→4b analysis (Yang & Li, arXiv:2508.15048): Asimov
//! significance, the κλ profile-likelihood scan with ggF/VBF coupling parameterisations,
//! working-point optimisation, weighted ROC curves with Poisson bands, and the ZZ-based
//! uncertainty study ([`uncertainty`]).
//!
//! Pure functions on numbers: no I/O except reading a yields file. See docs/STATISTICS.md.

mod error;
mod kappa;
mod likelihood;
mod linalg;
mod minimise;
mod poisson;
mod roc;
mod scan;
mod significance;
pub mod uncertainty;
mod working_point;
mod yields;

pub use error::{Result, StatsError};
pub use kappa::{Couplings, GgfModel, SignalModel, VbfModel};
pub use likelihood::{Correlation, CountingLikelihood, NuisanceTreatment, Profile, Response};
pub use poisson::{ONE_SIGMA_CL, garwood_interval};
pub use roc::{BandedYield, RocPoint, weighted_roc};
pub use scan::{Interval, Scan, ScanConfig, ScanPoint, scan_kl};
pub use significance::{asimov_significance, asimov_significance_rel};
pub use working_point::{ProcessCounts, WorkingPoint, best_working_point, scan_working_points};
pub use yields::{GgfBenchmark, Scheme, VbfBenchmark, YieldTable};

/// The paper's yields table, `configs/paper_yields.toml`, compiled in for the tests.
#[cfg(test)]
const PAPER_YIELDS: &str = include_str!("../../configs/paper_yields.toml");
