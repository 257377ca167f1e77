//! The module test harness: build a batch by hand, run one module on it, check its columns.
//!
//! ```
//! use hh4b_framework::harness::BatchBuilder;
//! let events = BatchBuilder::new(2)
//!     .f32("pfcand_sum_pt", &[10.0, 20.0])
//!     .list_f32("part_px", &[&[1.0, 2.0], &[]])
//!     .build();
//! assert_eq!(events.num_rows(), 2);
//! ```

use crate::batch::EventBatch;
use crate::column::same_shape;
use crate::error::ModuleError;
use crate::jagged::JaggedBuilder;
use crate::module::{Analyzer, BuildContext, Configurable, Filter, Producer};
use arrow::array::{
    Array, ArrayRef, Float32Array, Float64Array, Int32Array, Int64Array, StringArray,
};
use arrow::datatypes::{Float32Type, Int32Type};
use std::path::PathBuf;
use std::sync::Arc;

/// Builds an [`EventBatch`] column by column.
#[derive(Debug)]
pub struct BatchBuilder {
    batch: EventBatch,
}

impl BatchBuilder {
    /// A batch of `rows` events.
    pub fn new(rows: usize) -> Self {
        BatchBuilder {
            batch: EventBatch::with_rows(rows),
        }
    }

    /// Adds any column; panics if its length is wrong (this is test code).
    pub fn column(mut self, name: &str, array: ArrayRef) -> Self {
        if let Err(e) = self.batch.insert(name, array) {
            panic!("BatchBuilder: {e}");
        }
        self
    }

    /// Adds a Float32 column.
    pub fn f32(self, name: &str, values: &[f32]) -> Self {
        self.column(name, Arc::new(Float32Array::from(values.to_vec())))
    }

    /// Adds a Float64 column.
    pub fn f64(self, name: &str, values: &[f64]) -> Self {
        self.column(name, Arc::new(Float64Array::from(values.to_vec())))
    }

    /// Adds an Int32 column.
    pub fn i32(self, name: &str, values: &[i32]) -> Self {
        self.column(name, Arc::new(Int32Array::from(values.to_vec())))
    }

    /// Adds an Int64 column.
    pub fn i64(self, name: &str, values: &[i64]) -> Self {
        self.column(name, Arc::new(Int64Array::from(values.to_vec())))
    }

    /// Adds a Utf8 column.
    pub fn utf8(self, name: &str, values: &[&str]) -> Self {
        self.column(name, Arc::new(StringArray::from(values.to_vec())))
    }

    /// Adds a `List<Float32>` column, one slice per event.
    pub fn list_f32(self, name: &str, events: &[&[f32]]) -> Self {
        let mut b = JaggedBuilder::<Float32Type>::default();
        events.iter().for_each(|e| b.push_event(e));
        self.column(name, b.finish())
    }

    /// Adds a `List<Int32>` column, one slice per event.
    pub fn list_i32(self, name: &str, events: &[&[i32]]) -> Self {
        let mut b = JaggedBuilder::<Int32Type>::default();
        events.iter().for_each(|e| b.push_event(e));
        self.column(name, b.finish())
    }

    /// The batch.
    pub fn build(self) -> EventBatch {
        self.batch
    }
}

/// A build context for tests: label `test`, outputs in `out_dir`.
pub fn context(out_dir: impl Into<PathBuf>) -> BuildContext {
    BuildContext {
        label: "test".into(),
        out_dir: out_dir.into(),
    }
}

/// Builds a module from TOML parameter text exactly as a config would (unknown keys and
/// type errors included); returns the messages a config check would print. Panics when the
/// module refuses with anything but [`ModuleError::Config`], the variant of build-time refusals.
pub fn configure<T: Configurable>(params: &str) -> Result<T, Vec<String>> {
    configure_in::<T>(params, &context(std::env::temp_dir()))
}

/// A fresh, empty directory under the system temp dir for one test (`hh4b-NAME-PID`).
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hh4b-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory under the temp dir");
    dir
}

/// The messages of parameters that must not configure (for modules that are not `Debug`, where
/// `configure(..).unwrap_err()` does not compile); panics if they do configure.
pub fn refused<T: Configurable>(params: &str) -> Vec<String> {
    match configure::<T>(params) {
        Ok(_) => panic!("{} accepted: {params}", T::TYPE),
        Err(e) => e,
    }
}

/// Like [`configure`] with a given build context.
pub fn configure_in<T: Configurable>(params: &str, ctx: &BuildContext) -> Result<T, Vec<String>> {
    let table: toml::Table = toml::from_str(params).map_err(|e| vec![e.to_string()])?;
    let p = crate::params::parse::<T::Params>(&table)?;
    match T::build(p, ctx) {
        Ok(module) => Ok(module),
        Err(e @ ModuleError::Config(_)) => Err(vec![e.to_string()]),
        Err(e) => panic!(
            "{}: a refusal at build time must be ModuleError::Config, got {e:?}",
            T::TYPE
        ),
    }
}

/// Runs a producer on `events` as the framework would (only its consumed columns visible)
/// and returns its products as a batch with columns `label.name`, checked against its
/// declarations.
pub fn produce(
    producer: &dyn Producer,
    label: &str,
    events: &EventBatch,
) -> Result<EventBatch, ModuleError> {
    let consumed = producer.consumes();
    let view = events.select(consumed.iter().map(|c| c.name.as_str()))?;
    for c in &consumed {
        let dt = view.column(&c.name)?.data_type().clone();
        if !c.ty.accepts(&dt) {
            return Err(ModuleError::batch(format!(
                "harness: column '{}' is {dt}, module expects {}",
                c.name, c.ty
            )));
        }
    }
    let arrays = producer.produce(&view)?;
    let specs = producer.produces();
    if arrays.len() != specs.len() {
        return Err(ModuleError::batch(format!(
            "returned {} products, declared {}",
            arrays.len(),
            specs.len()
        )));
    }
    let mut out = EventBatch::with_rows(events.num_rows());
    for (spec, array) in specs.iter().zip(arrays) {
        if !same_shape(array.data_type(), &spec.data_type) {
            return Err(ModuleError::batch(format!(
                "product '{}' is {}, declared {}",
                spec.name,
                array.data_type(),
                spec.data_type
            )));
        }
        out.insert(&format!("{label}.{}", spec.name), array)?;
    }
    Ok(out)
}

/// Runs a filter on `events` (only its consumed columns visible); nulls count as failures.
pub fn filter(filter: &dyn Filter, events: &EventBatch) -> Result<Vec<bool>, ModuleError> {
    let view = events.select(filter.consumes().iter().map(|c| c.name.as_str()))?;
    let d = filter.filter(&view)?;
    if d.len() != events.num_rows() {
        return Err(ModuleError::batch(format!(
            "returned {} decisions for {} events",
            d.len(),
            events.num_rows()
        )));
    }
    Ok((0..d.len()).map(|i| d.is_valid(i) && d.value(i)).collect())
}

/// Fills an analyzer with each batch in its own accumulator and merges them in order, as the
/// framework does.
pub fn analyze<A: Analyzer>(analyzer: &A, batches: &[EventBatch]) -> Result<A::Acc, ModuleError> {
    let mut total = analyzer.new_accumulator();
    for b in batches {
        let view = b.select(analyzer.consumes().iter().map(|c| c.name.as_str()))?;
        let mut acc = analyzer.new_accumulator();
        analyzer.fill(&mut acc, &view)?;
        analyzer.merge(&mut total, acc);
    }
    Ok(total)
}
