//! `ToySource`: toy events from the built-in generator (`hh4b-toygen`), generated in
//! parallel by the worker threads; an event depends only on (seed, process, event number).

use hh4b_framework::arrow::datatypes::SchemaRef;
use hh4b_framework::error::did_you_mean;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use hh4b_toygen::{Generator, Process};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`ToySource`]: one process (`process`, `events`) or several (`samples`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToySourceParams {
    /// Process: hh4b, h1h2, zz4b, zh4b, qcd or ttbar (docs/TOY_GENERATOR.md).
    #[serde(default)]
    pub process: Option<String>,
    /// Number of events.
    #[serde(default)]
    pub events: Option<u64>,
    /// Several processes in one job, one after the other (instead of `process` and `events`):
    /// `[{ process = "hh4b", events = 4000 }, { process = "qcd", events = 20000 }]`.
    #[serde(default)]
    pub samples: Vec<ToySample>,
    /// Random seed.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Number of the first event (to continue a sample with the same seed).
    #[serde(default)]
    pub first_event: u64,
}

/// One process of a several-process [`ToySource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToySample {
    /// Process name, as `process`.
    pub process: String,
    /// Number of events of this process.
    pub events: u64,
}

fn default_seed() -> u64 {
    1
}

/// One process's stretch of events: a generator and the event numbers still to hand out.
struct Stretch {
    generator: Arc<Generator>,
    next: u64,
    end: u64,
}

/// Generates toy events, one process after the other.
pub struct ToySource {
    stretches: Vec<Stretch>,
    /// The stretch now being handed out.
    current: usize,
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
        let samples = match (p.process, p.events, p.samples.is_empty()) {
            (Some(process), Some(events), true) => vec![ToySample { process, events }],
            (None, None, false) => p.samples,
            _ => {
                return Err(ModuleError::batch(
                    "give either `process` and `events`, or `samples` (a list of { process, events })",
                ));
            }
        };
        let mut stretches = Vec::with_capacity(samples.len());
        for s in &samples {
            let process = parse_process(&s.process)?;
            if stretches
                .iter()
                .any(|t: &Stretch| t.generator.process() == process)
            {
                return Err(ModuleError::batch(format!(
                    "process '{}' is listed twice in samples",
                    s.process
                )));
            }
            let end = p
                .first_event
                .checked_add(s.events)
                .filter(|&e| e <= i64::MAX as u64)
                .ok_or_else(|| {
                    ModuleError::batch("first_event + events does not fit a 64-bit event number")
                })?;
            stretches.push(Stretch {
                generator: Arc::new(Generator::new(process, p.seed)),
                next: p.first_event,
                end,
            });
        }
        Ok(ToySource {
            stretches,
            current: 0,
            events: samples.iter().map(|s| s.events).sum(),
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
        // A batch never spans two processes.
        while let Some(stretch) = self.stretches.get_mut(self.current) {
            let rows = (stretch.end - stretch.next).min(max_rows as u64) as usize;
            if rows == 0 {
                self.current += 1;
                continue;
            }
            let (generator, first) = (stretch.generator.clone(), stretch.next);
            stretch.next += rows as u64;
            return Ok(Some(PendingBatch::deferred(rows, move || {
                generator
                    .generate_batch(first, rows)
                    .map_err(|e| ModuleError::batch(e.to_string()))
            })));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::AsArray;
    use hh4b_framework::arrow::datatypes::Int64Type;
    use hh4b_framework::harness::{configure, refused};

    /// (process, first event number, rows) of every batch.
    fn batches(params: &str, max_rows: usize) -> Vec<(String, i64, usize)> {
        let mut source: ToySource = configure(params).unwrap();
        let mut out = Vec::new();
        while let Some(pending) = source.next_batch(max_rows).unwrap() {
            let b = pending.materialize().unwrap();
            let process = b.column_by_name("process").unwrap().as_string::<i32>();
            let event = b
                .column_by_name("event")
                .unwrap()
                .as_primitive::<Int64Type>();
            assert!((0..b.num_rows()).all(|i| process.value(i) == process.value(0)));
            out.push((process.value(0).to_string(), event.value(0), b.num_rows()));
        }
        out
    }

    #[test]
    fn several_samples_follow_each_other_without_mixing_a_batch() {
        let got = batches(
            "samples = [{ process = 'hh4b', events = 5 }, { process = 'qcd', events = 3 }]",
            4,
        );
        let expect = [("hh4b", 0, 4), ("hh4b", 4, 1), ("qcd", 0, 3)];
        let expect: Vec<(String, i64, usize)> = expect
            .iter()
            .map(|(p, e, n)| (p.to_string(), *e, *n))
            .collect();
        assert_eq!(got, expect);
        let source: ToySource = configure(
            "samples = [{ process = 'hh4b', events = 5 }, { process = 'qcd', events = 3 }]",
        )
        .unwrap();
        assert_eq!(source.total_events(), Some(8));
    }

    #[test]
    fn a_sample_is_the_same_events_alone_or_among_others() {
        let alone: ToySource = configure("process = 'qcd'\nevents = 3\nseed = 7").unwrap();
        let among: ToySource = configure(
            "seed = 7\nsamples = [{ process = 'ttbar', events = 2 }, { process = 'qcd', events = 3 }]",
        )
        .unwrap();
        let last = |mut s: ToySource| {
            let mut b = None;
            while let Some(p) = s.next_batch(16).unwrap() {
                b = Some(p.materialize().unwrap());
            }
            b.unwrap()
        };
        let (a, b) = (last(alone), last(among));
        assert_eq!(a.num_rows(), 3);
        assert_eq!(a, b);
    }

    #[test]
    fn one_form_or_the_other_and_no_process_twice() {
        let e = refused::<ToySource>("process = 'qcd'");
        assert!(
            e[0].contains("either `process` and `events`, or `samples`"),
            "{e:?}"
        );
        let e = refused::<ToySource>(
            "process = 'qcd'\nevents = 1\nsamples = [{ process = 'hh4b', events = 1 }]",
        );
        assert!(e[0].contains("either"), "{e:?}");
        let e = refused::<ToySource>(
            "samples = [{ process = 'qcd', events = 1 }, { process = 'qcd', events = 2 }]",
        );
        assert!(e[0].contains("'qcd' is listed twice"), "{e:?}");
        let e = refused::<ToySource>("samples = [{ process = 'qcdd', events = 1 }]");
        assert!(e[0].contains("did you mean 'qcd'"), "{e:?}");
        assert!(
            batches("samples = [{ process = 'qcd', events = 0 }]", 4).is_empty(),
            "an empty sample gives no batch"
        );
    }
}
