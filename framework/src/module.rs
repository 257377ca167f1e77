//! The module traits: sources, producers, filters, analyzers and outputs.
//!
//! Modules are configured once from typed parameters ([`Configurable`]) and then shared by
//! all worker threads, so every method takes `&self`; per-thread state lives in accumulators.

use crate::batch::EventBatch;
use crate::column::{ColumnSpec, ProductSpec};
use crate::error::ModuleError;
use arrow::array::{ArrayRef, BooleanArray, RecordBatch};
use arrow::datatypes::SchemaRef;
use schemars::JsonSchema;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a module is, as the schedule sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModuleKind {
    /// Delivers events.
    Source,
    /// Adds columns.
    Producer,
    /// Decides per event whether a path goes on.
    Filter,
    /// Accumulates a summary of events (histograms, tables).
    Analyzer,
    /// Writes the selected events.
    Output,
}

impl std::fmt::Display for ModuleKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = match self {
            ModuleKind::Source => "source",
            ModuleKind::Producer => "producer",
            ModuleKind::Filter => "filter",
            ModuleKind::Analyzer => "analyzer",
            ModuleKind::Output => "output",
        };
        f.write_str(name)
    }
}

/// What a module may know while it is being built.
#[derive(Debug, Clone)]
pub struct BuildContext {
    /// The module's label in the config (for the source: "source").
    pub label: String,
    /// The run's output directory; output files are relative to it.
    pub out_dir: PathBuf,
}

impl BuildContext {
    /// A path in the output directory.
    pub fn output_path(&self, relative: impl AsRef<Path>) -> PathBuf {
        self.out_dir.join(relative)
    }
}

/// A module type that can be built from its parameters as written in a config.
pub trait Configurable: Sized {
    /// The type name used in configs (`type = "..."`).
    const TYPE: &'static str;
    /// One line saying what the module does, for `hh4b describe`.
    const SUMMARY: &'static str;
    /// The parameters, with doc comments, defaults and validation.
    type Params: DeserializeOwned + JsonSchema;
    /// Builds the module; everything that can be checked before the first event is checked here.
    fn build(params: Self::Params, ctx: &BuildContext) -> Result<Self, ModuleError>;
}

/// A batch the source has read or planned; decoding may be deferred to a worker thread.
pub struct PendingBatch {
    rows: usize,
    part: usize,
    origin: Option<BatchOrigin>,
    work: Box<dyn FnOnce() -> Result<RecordBatch, ModuleError> + Send>,
}

impl PendingBatch {
    /// A batch that is already decoded.
    pub fn ready(batch: RecordBatch) -> Self {
        PendingBatch {
            rows: batch.num_rows(),
            part: 0,
            origin: None,
            work: Box::new(move || Ok(batch)),
        }
    }

    /// A batch of `rows` events decoded (or generated) later by whichever worker picks it up.
    pub fn deferred(
        rows: usize,
        work: impl FnOnce() -> Result<RecordBatch, ModuleError> + Send + 'static,
    ) -> Self {
        PendingBatch {
            rows,
            part: 0,
            origin: None,
            work: Box::new(work),
        }
    }

    /// The same batch, said to hold events of part `part` of the source ([`Source::parts`]).
    pub fn in_part(self, part: usize) -> Self {
        PendingBatch { part, ..self }
    }

    /// The same batch passed through `f` once decoded (on the worker that decodes it).
    pub fn map(
        self,
        f: impl FnOnce(RecordBatch) -> Result<RecordBatch, ModuleError> + Send + 'static,
    ) -> Self {
        let work = self.work;
        PendingBatch {
            rows: self.rows,
            part: self.part,
            origin: self.origin,
            work: Box::new(move || work().and_then(f)),
        }
    }

    /// The number of events it holds.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The same batch, said to come from `input` (a file, a toy sample), from its row
    /// `first_row` on where rows can be told: errors on one event then say where it was read.
    pub fn from_input(self, input: Arc<str>, first_row: Option<u64>) -> Self {
        PendingBatch {
            origin: Some(BatchOrigin { input, first_row }),
            ..self
        }
    }

    /// Where its events were read, if the source said.
    pub fn origin(&self) -> Option<&BatchOrigin> {
        self.origin.as_ref()
    }

    /// The part of the source its events belong to ([`Source::parts`]; 0 for a source
    /// that has none).
    pub fn part(&self) -> usize {
        self.part
    }

    /// Decodes the batch and checks that it holds the promised number of events.
    pub fn materialize(self) -> Result<RecordBatch, ModuleError> {
        let batch = (self.work)()?;
        if batch.num_rows() != self.rows {
            return Err(ModuleError::batch(format!(
                "delivered {} events where {} were announced",
                batch.num_rows(),
                self.rows
            )));
        }
        Ok(batch)
    }
}

/// Where a batch's events were read: an input, and the row of its first event there.
#[derive(Debug, Clone)]
pub struct BatchOrigin {
    input: Arc<str>,
    first_row: Option<u64>,
}

impl BatchOrigin {
    /// Where the batch's `row`-th event was read: `row 17 of FILE`, or the input alone.
    pub fn describe(&self, row: usize) -> String {
        match self.first_row {
            Some(first) => format!("row {} of {}", first + row as u64, self.input),
            None => self.input.to_string(),
        }
    }
}

/// Delivers events in order, in batches of at most the requested size.
pub trait Source: Send {
    /// The columns every batch will have, known before the first event.
    fn schema(&self) -> SchemaRef;
    /// The number of events it will deliver, if known (for the progress bar).
    fn total_events(&self) -> Option<u64>;
    /// Where its events come from, for messages ("data/a.parquet and 3 more files").
    fn origin(&self) -> String {
        "the source".to_string()
    }
    /// The next batch of at most `max_rows` events, or `None` at the end.
    ///
    /// Batch boundaries must not depend on the thread count: they are part of what makes
    /// outputs identical for any number of threads.
    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError>;

    /// The parts its events fall into, in order: the units a job is split into shards by
    /// (`hh4b run --shard I/N`), with the events of each (an estimate where events are
    /// filtered as they are read; it only balances the shards). A batch never spans two
    /// parts, and a part's events and batches are the same whichever other parts are read.
    /// `None` (the default): the source cannot be split.
    fn parts(&self) -> Option<Vec<u64>> {
        None
    }

    /// From now on delivers only the events of `parts` (a range within [`Source::parts`], as
    /// the executor checks), as the whole source would deliver them; batches keep their parts'
    /// numbers.
    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        let _ = parts;
        Err(ModuleError::batch(
            "this source cannot be split into shards",
        ))
    }

    /// The input files it left out because they could not be read (`on_bad_file = "skip"`).
    fn skipped_files(&self) -> Vec<crate::report::SkippedFile> {
        Vec::new()
    }
}

/// Adds product columns; a pure function of each event's consumed columns.
pub trait Producer: Send + Sync {
    /// The columns it reads.
    fn consumes(&self) -> Vec<ColumnSpec>;
    /// The columns it adds (named `label.name` by the framework).
    fn produces(&self) -> Vec<ProductSpec>;
    /// Computes the products, one array per [`Producer::produces`] entry, one row per event.
    ///
    /// `events` holds only the consumed columns and only the events some path still needs.
    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError>;
}

/// Decides per event whether a path goes on.
pub trait Filter: Send + Sync {
    /// The columns it reads.
    fn consumes(&self) -> Vec<ColumnSpec>;
    /// One decision per event (a null counts as a failure).
    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError>;
}

/// Accumulates a summary of the events, per batch, merged in input order at the end.
///
/// Each batch is filled into a fresh accumulator on a worker thread and the accumulators are
/// merged in input order: those of one part of the source ([`Source::parts`]) first, then
/// the parts' in order. So floating-point sums depend neither on the thread count nor on how
/// the job is split into shards, whose parts' accumulators are saved (serialized) and merged
/// by `hh4b merge` in the same order.
pub trait Analyzer: Send + Sync {
    /// What it accumulates.
    type Acc: Send + Serialize + DeserializeOwned + 'static;
    /// The columns it reads.
    fn consumes(&self) -> Vec<ColumnSpec>;
    /// An empty accumulator.
    fn new_accumulator(&self) -> Self::Acc;
    /// Adds the events of a batch.
    fn fill(&self, acc: &mut Self::Acc, events: &EventBatch) -> Result<(), ModuleError>;
    /// Adds `other` (later events) into `acc`.
    fn merge(&self, acc: &mut Self::Acc, other: Self::Acc);
    /// Writes the result at the end of the job; returns the files it wrote.
    fn finish(&self, acc: Self::Acc) -> Result<Vec<PathBuf>, ModuleError>;
}

/// Writes selected events; runs on one thread and sees batches in input order.
pub trait Output: Send {
    /// Prepares to write events of `schema` (called before the first event).
    fn open(&mut self, schema: SchemaRef) -> Result<(), ModuleError>;
    /// Writes a batch of selected events.
    fn write(&mut self, batch: &RecordBatch) -> Result<(), ModuleError>;
    /// Completes the output so that it reads as complete; returns the files written.
    fn commit(&mut self) -> Result<Vec<PathBuf>, ModuleError>;
    /// Removes whatever was written (the job failed).
    fn abort(&mut self);

    /// Merging shards (`hh4b merge`): appends the events of `file`, which this output wrote
    /// as `relative` (to its output directory) in one shard. Called for every shard in order,
    /// between [`Output::open`] and [`Output::commit`], so that the merged files are what one
    /// unsharded job would have written.
    fn append_shard_file(&mut self, file: &Path, relative: &Path) -> Result<(), ModuleError> {
        let _ = relative;
        Err(ModuleError::batch(format!(
            "cannot merge {}: this output does not support shards",
            file.display()
        )))
    }
}

/// An analyzer with its accumulator type erased, as the schedule holds it.
pub(crate) trait DynAnalyzer: Send + Sync {
    fn consumes(&self) -> Vec<ColumnSpec>;
    fn new_accumulator(&self) -> Box<dyn Any + Send>;
    fn fill(&self, acc: &mut (dyn Any + Send), events: &EventBatch) -> Result<(), ModuleError>;
    fn merge(&self, acc: &mut (dyn Any + Send), other: Box<dyn Any + Send>);
    fn finish(&self, acc: Box<dyn Any + Send>) -> Result<Vec<PathBuf>, ModuleError>;
    /// The accumulator as bytes, for a shard's saved state.
    fn save(&self, acc: &(dyn Any + Send)) -> Result<Vec<u8>, ModuleError>;
    /// An accumulator from [`DynAnalyzer::save`]'s bytes.
    fn load(&self, bytes: &[u8]) -> Result<Box<dyn Any + Send>, ModuleError>;
}

impl<A: Analyzer> DynAnalyzer for A {
    fn consumes(&self) -> Vec<ColumnSpec> {
        Analyzer::consumes(self)
    }
    fn new_accumulator(&self) -> Box<dyn Any + Send> {
        Box::new(Analyzer::new_accumulator(self))
    }
    fn fill(&self, acc: &mut (dyn Any + Send), events: &EventBatch) -> Result<(), ModuleError> {
        let acc = acc
            .downcast_mut::<A::Acc>()
            .ok_or_else(|| ModuleError::batch("internal: accumulator of another analyzer"))?;
        Analyzer::fill(self, acc, events)
    }
    fn merge(&self, acc: &mut (dyn Any + Send), other: Box<dyn Any + Send>) {
        if let (Some(acc), Ok(other)) = (acc.downcast_mut::<A::Acc>(), other.downcast::<A::Acc>()) {
            Analyzer::merge(self, acc, *other);
        }
    }
    fn finish(&self, acc: Box<dyn Any + Send>) -> Result<Vec<PathBuf>, ModuleError> {
        let acc = acc
            .downcast::<A::Acc>()
            .map_err(|_| ModuleError::batch("internal: accumulator of another analyzer"))?;
        Analyzer::finish(self, *acc)
    }
    fn save(&self, acc: &(dyn Any + Send)) -> Result<Vec<u8>, ModuleError> {
        let acc = acc
            .downcast_ref::<A::Acc>()
            .ok_or_else(|| ModuleError::batch("internal: accumulator of another analyzer"))?;
        bincode::serde::encode_to_vec(acc, bincode::config::standard())
            .map_err(|e| ModuleError::batch(format!("cannot save the accumulator: {e}")))
    }
    fn load(&self, bytes: &[u8]) -> Result<Box<dyn Any + Send>, ModuleError> {
        let (acc, read): (A::Acc, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| ModuleError::batch(format!("a saved accumulator: {e}")))?;
        if read != bytes.len() {
            return Err(ModuleError::batch(
                "a saved accumulator has trailing bytes (another analyzer's?)",
            ));
        }
        Ok(Box::new(acc))
    }
}
