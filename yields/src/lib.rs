//! Yields of hh4b ntuples in SQL.
//!
//! A [`Catalog`] is a DataFusion session over the ntuple Parquet files a job wrote: plain
//! tables from files, directories or globs, and, from a [samples file](samples), one table per
//! process and the `events` view with `process`, `is_signal` and the per-event `weight`
//! σ·BR·L / N_gen. The analysis's functions ([`udf`]: `in_ellipse`, `in_circle`, `asimov_z`,
//! `d_hh`) are registered on every session. On top: [`format`] writes results for people or
//! programs, [`working_point`] scans a discriminant threshold for the best Z_A (with the
//! paper's QCD transfer-factor trick), [`roc`] draws ROC curves scaled to yields, and
//! [`queries`] runs the named queries of an analysis config at the end of a job, with
//! [`query_plot`] drawing their results.

pub mod analysis_steps;
pub mod catalog;
pub mod error;
pub mod event_weight;
pub mod format;
pub mod mass_points;
pub mod queries;
pub mod query_plot;
pub mod roc;
pub mod samples;
pub mod udf;
pub mod working_point;

pub use catalog::{Catalog, QueryResult};
pub use error::{Result, YieldsError};
pub use format::{Format, render};
pub use mass_points::mass_points;
pub use queries::AnalysisQueries;
pub use roc::{RocCurve, Strategy, plot_roc, roc_curves};
pub use samples::{Sample, SampleKind, SampleSet};
pub use working_point::{
    LooseWindow, PAPER_WORKING_POINT, ScanRequest, ScanResult, default_thresholds, plot_scan, scan,
};
