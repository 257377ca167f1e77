//! `ToySource`: toy events from the built-in generator (`hh4b-toygen`), generated in
//! parallel by the worker threads; an event depends only on (seed, process, event number).

use hh4b_framework::arrow::datatypes::SchemaRef;
use hh4b_framework::error::did_you_mean;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use hh4b_toygen::{Generator, Process};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`ToySource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToySourceParams {
    /// Process: hh4b, h1h2, zz4b, zh4b, qcd or ttbar (docs/TOY_GENERATOR.md).
    pub process: String,
    /// Number of events.
    pub events: u64,
    /// Random seed.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Number of the first event (to continue a sample with the same seed).
    #[serde(default)]
    pub first_event: u64,
}

fn default_seed() -> u64 {
    1
}

/// Generates toy events.
pub struct ToySource {
    generator: Arc<Generator>,
    next: u64,
    end: u64,
    events: u64,
}

/// Reads a process name, suggesting the nearest on a typo.
pub fn parse_process(name: &str) -> Result<Process, ModuleError> {
    name.parse::<Process>().map_err(|_| {
        let names: Vec<&str> = Process::all().iter().map(|p| p.name()).collect();
        ModuleError::batch(format!(
            "unknown process '{name}'{} (known: {})",
            did_you_mean(name, names.iter().copied()),
            names.join(", ")
        ))
    })
}

impl Configurable for ToySource {
    const TYPE: &'static str = "ToySource";
    const SUMMARY: &'static str =
        "Generates toy PUPPI-particle events (hh4b, h1h2, zz4b, zh4b, qcd, ttbar) in parallel";
    type Params = ToySourceParams;

    fn build(p: ToySourceParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let process = parse_process(&p.process)?;
        let end = p
            .first_event
            .checked_add(p.events)
            .filter(|&e| e <= i64::MAX as u64)
            .ok_or_else(|| {
                ModuleError::batch("first_event + events does not fit a 64-bit event number")
            })?;
        Ok(ToySource {
            generator: Arc::new(Generator::new(process, p.seed)),
            next: p.first_event,
            end,
            events: p.events,
        })
    }
}

impl Source for ToySource {
    fn schema(&self) -> SchemaRef {
        Generator::schema()
    }

    fn total_events(&self) -> Option<u64> {
        Some(self.events)
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        let rows = (self.end - self.next).min(max_rows as u64) as usize;
        if rows == 0 {
            return Ok(None);
        }
        let (generator, first) = (self.generator.clone(), self.next);
        self.next += rows as u64;
        Ok(Some(PendingBatch::deferred(rows, move || {
            generator
                .generate_batch(first, rows)
                .map_err(|e| ModuleError::batch(e.to_string()))
        })))
    }
}
