//! Histogram sinks: the symmetrised mass plane, the summed p(m1, m2) and 1D histograms of any
//! column, weighted and split by process, merged in input order, written as JSON and PNG.

pub mod axis;
pub mod columns;
pub mod hist;
mod histogram_1d;
mod mass_plane;
pub mod sink;
mod summed_probability;

pub use histogram_1d::{Histogram1D, Histogram1DParams};
pub use mass_plane::{MassPlane, MassPlaneParams};
pub use summed_probability::{SummedProbability, SummedProbabilityParams};
