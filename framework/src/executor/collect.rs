//! The in-order stage: writes outputs, merges accumulators and adds up counters and timings.

use super::batch::Processed;
use super::stats::{StepCount, Timing};
use crate::error::FrameworkError;
use crate::job::{EndKind, Schedule};
use crate::module::Output;
use crate::report::{
    EndModuleReport, ModuleInPath, ModuleTime, PathReport, TimeReport, TrigReport,
};
use hdrhistogram::Histogram;
use std::any::Any;
use std::path::PathBuf;

/// Timing of one module over the whole job.
struct TimingTotal {
    calls: u64,
    events: u64,
    nanos: u64,
    per_event: Option<Histogram<u64>>,
}

impl TimingTotal {
    fn new() -> Self {
        TimingTotal {
            calls: 0,
            events: 0,
            nanos: 0,
            per_event: Histogram::new_with_bounds(1, 3_600_000_000_000, 3).ok(),
        }
    }

    fn add(&mut self, t: &Timing) {
        self.calls += t.calls;
        self.events += t.events;
        self.nanos += t.nanos;
        if let Some(h) = &mut self.per_event {
            for &(ns, n) in &t.samples {
                h.saturating_record_n(ns, n);
            }
        }
    }

    fn report(&self, label: &str, type_name: &str, all_nanos: u64) -> ModuleTime {
        let ms = |ns: u64| ns as f64 / 1e6;
        let quantile = |q: f64| {
            self.per_event
                .as_ref()
                .map(|h| ms(h.value_at_quantile(q)))
                .unwrap_or(0.0)
        };
        ModuleTime {
            label: label.to_string(),
            type_name: type_name.to_string(),
            events: self.events,
            calls: self.calls,
            total_seconds: self.nanos as f64 / 1e9,
            mean_ms: if self.events > 0 {
                ms(self.nanos) / self.events as f64
            } else {
                0.0
            },
            p50_ms: quantile(0.5),
            p99_ms: quantile(0.99),
            max_ms: self.per_event.as_ref().map(|h| ms(h.max())).unwrap_or(0.0),
            share: if all_nanos > 0 {
                self.nanos as f64 / all_nanos as f64
            } else {
                0.0
            },
        }
    }
}

/// Everything gathered from the processed batches, in input order.
pub(crate) struct Collector {
    events: u64,
    skipped: u64,
    steps: Vec<Vec<StepCount>>,
    paths: Vec<StepCount>,
    end_events: Vec<u64>,
    timing: Vec<TimingTotal>,
    source: TimingTotal,
    accumulators: Vec<Option<Box<dyn Any + Send>>>,
}

impl Collector {
    pub fn new(s: &Schedule) -> Self {
        Collector {
            events: 0,
            skipped: 0,
            steps: s
                .paths
                .iter()
                .map(|p| vec![StepCount::default(); p.steps.len()])
                .collect(),
            paths: vec![StepCount::default(); s.paths.len()],
            end_events: vec![0; s.end_modules.len()],
            timing: (0..s.nodes.len() + s.end_modules.len())
                .map(|_| TimingTotal::new())
                .collect(),
            source: TimingTotal::new(),
            accumulators: (0..s.end_modules.len()).map(|_| None).collect(),
        }
    }

    /// Takes in the next batch in input order; returns its number of events.
    pub fn absorb(
        &mut self,
        s: &Schedule,
        p: Processed,
        outputs: &mut [Box<dyn Output>],
    ) -> Result<u64, FrameworkError> {
        for (i, (rows, acc)) in p.output_rows.into_iter().zip(p.accumulators).enumerate() {
            let m = &s.end_modules[i];
            match (&m.kind, rows, acc) {
                (EndKind::Output(o, _), Some(rows), _) if rows.num_rows() > 0 => {
                    let start = std::time::Instant::now();
                    outputs[*o]
                        .write(&rows)
                        .map_err(|e| FrameworkError::Module {
                            label: m.label.clone(),
                            type_name: m.type_name.clone(),
                            event: None,
                            error: e,
                        })?;
                    let mut t = Timing::default();
                    t.record(start.elapsed(), 0);
                    self.timing[s.nodes.len() + i].add(&t);
                }
                (EndKind::Analyzer(a), _, Some(acc)) => match &mut self.accumulators[i] {
                    Some(total) => a.merge(total.as_mut(), acc),
                    slot @ None => *slot = Some(acc),
                },
                _ => {}
            }
        }
        let st = p.stats;
        self.events += st.events;
        self.skipped += st.skipped;
        for (total, batch) in self.steps.iter_mut().zip(&st.steps) {
            for (t, b) in total.iter_mut().zip(batch) {
                t.add(*b);
            }
        }
        for (t, b) in self.paths.iter_mut().zip(&st.paths) {
            t.add(*b);
        }
        for (t, b) in self.end_events.iter_mut().zip(&st.end_events) {
            *t += b;
        }
        for (t, b) in self.timing.iter_mut().zip(&st.timing) {
            t.add(b);
        }
        self.source.add(&st.source);
        Ok(st.events)
    }

    /// Lets every analyzer write its result; returns the files written.
    pub fn finish_analyzers(&mut self, s: &Schedule) -> Result<Vec<PathBuf>, FrameworkError> {
        let mut files = Vec::new();
        for (i, m) in s.end_modules.iter().enumerate() {
            if let EndKind::Analyzer(a) = &m.kind {
                let acc = self.accumulators[i]
                    .take()
                    .unwrap_or_else(|| a.new_accumulator());
                let written = a.finish(acc).map_err(|e| FrameworkError::Module {
                    label: m.label.clone(),
                    type_name: m.type_name.clone(),
                    event: None,
                    error: e,
                })?;
                files.extend(written);
            }
        }
        Ok(files)
    }

    /// The cut-flow and timing reports.
    pub fn reports(
        &self,
        s: &Schedule,
        wall_seconds: f64,
        threads: usize,
    ) -> (TrigReport, TimeReport) {
        let paths = s
            .paths
            .iter()
            .zip(&self.paths)
            .zip(&self.steps)
            .map(|((plan, count), steps)| PathReport {
                name: plan.name.clone(),
                visited: count.visited,
                passed: count.passed,
                failed: count.visited - count.passed - count.errors,
                errors: count.errors,
                modules: plan
                    .steps
                    .iter()
                    .zip(steps)
                    .map(|(step, c)| {
                        let node = &s.nodes[step.node];
                        let bang = if step.inverted { "!" } else { "" };
                        ModuleInPath {
                            label: format!("{bang}{}", node.label),
                            type_name: node.type_name.clone(),
                            visited: c.visited,
                            passed: c.passed,
                            failed: c.visited - c.passed - c.errors,
                            errors: c.errors,
                        }
                    })
                    .collect(),
            })
            .collect();
        let end_modules = s
            .end_modules
            .iter()
            .zip(&self.end_events)
            .map(|(m, &events)| EndModuleReport {
                label: m.label.clone(),
                type_name: m.type_name.clone(),
                events,
            })
            .collect();
        let trig = TrigReport {
            events_read: self.events,
            events_skipped: self.skipped,
            paths,
            end_modules,
        };

        let all_nanos = self.source.nanos + self.timing.iter().map(|t| t.nanos).sum::<u64>();
        let mut modules = vec![self.source.report("source", &s.source_label, all_nanos)];
        for (i, n) in s.nodes.iter().enumerate() {
            if self.timing[i].calls > 0 {
                modules.push(self.timing[i].report(&n.label, &n.type_name, all_nanos));
            }
        }
        for (i, m) in s.end_modules.iter().enumerate() {
            let mut t = self.timing[s.nodes.len() + i].report(&m.label, &m.type_name, all_nanos);
            t.events = self.end_events[i];
            modules.push(t);
        }
        let time = TimeReport {
            wall_seconds,
            threads,
            events: self.events,
            events_per_second: if wall_seconds > 0.0 {
                self.events as f64 / wall_seconds
            } else {
                0.0
            },
            modules,
        };
        (trig, time)
    }
}
