//! The hh4b engine: event batches, module traits, registry, config, schedule, streaming
//! executor, reports and a module test harness.
//!
//! A job is a TOML config of modules and paths ([`config`]). [`job::Job::build`] builds every
//! module from its typed parameters through the [`registry`] and checks the whole job before
//! the first event; [`executor::run`] streams Arrow record batches from the source through
//! the paths and end paths and ends with a [`report::TrigReport`] and [`report::TimeReport`].

pub mod anchors;
pub mod atomic_file;
pub mod batch;
pub mod column;
pub mod config;
pub mod error;
pub mod executor;
pub mod harness;
pub mod jagged;
pub mod job;
mod mapping;
pub mod module;
pub mod panic_guard;
pub mod params;
mod progress;
pub mod registry;
pub mod report;
mod schedule;
pub mod shard;
pub mod workflow;

pub use batch::EventBatch;
pub use column::{ColumnSpec, ColumnType, ProductSpec, list_of};
pub use config::{Config, OnError};
pub use error::{ColumnError, ConfigError, FrameworkError, ModuleError};
pub use jagged::{Jagged, JaggedBuilder, Nested, NestedBuilder};
pub use job::Job;
pub use module::{
    Analyzer, BuildContext, Configurable, Filter, ModuleKind, Output, PendingBatch, Producer,
    Source,
};
pub use registry::Registry;

/// Re-exported so modules use the framework's Arrow.
pub use arrow;
