//! Physics and I/O modules of hh4b, and the registry that names them for configs.

pub mod column_summary;
pub mod cut;
pub mod io;
pub mod multiplicity;

use hh4b_framework::Registry;

/// Every module type of this crate, by the name configs use.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_source::<io::ParquetSource>();
    r.add_source::<io::ToySource>();
    r.add_producer::<multiplicity::Multiplicity>();
    r.add_filter::<cut::Cut>();
    r.add_analyzer::<column_summary::ColumnSummary>();
    r.add_output::<io::ParquetOutput>();
    r
}
