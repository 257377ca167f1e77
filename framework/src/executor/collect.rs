//! The in-order stage: writes outputs, merges accumulators and adds up counters and timings.

use super::batch::Processed;
use super::state::{SavedPart, ShardState, TimingState};
use super::stats::{StepCount, Timing};
use crate::error::FrameworkError;
use crate::module::Output;
use crate::report::{
    EndModuleReport, ModuleInPath, ModuleTime, PathReport, SkippedFile, TimeReport, TrigReport,
};
use crate::schedule::{EndKind, EndModule, Schedule};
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

    fn state(&self) -> TimingState {
        TimingState {
            calls: self.calls,
            events: self.events,
            nanos: self.nanos,
            per_event: self
                .per_event
                .iter()
                .flat_map(|h| h.iter_recorded())
                .map(|v| (v.value_iterated_to(), v.count_at_value()))
                .collect(),
        }
    }

    /// Adds a shard's timing: its histogram's values fall in the same buckets again.
    fn add_state(&mut self, t: &TimingState) {
        self.calls += t.calls;
        self.events += t.events;
        self.nanos += t.nanos;
        if let Some(h) = &mut self.per_event {
            for &(ns, n) in &t.per_event {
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
    /// Per end module: the analyzers' accumulators of the parts closed so far, merged.
    accumulators: Vec<Option<Box<dyn Any + Send>>>,
    /// The part being filled, and its accumulators (per end module).
    part: Option<(usize, Vec<Option<Box<dyn Any + Send>>>)>,
    /// In a shard: each closed part's accumulators, saved instead of merged.
    saved: Option<Vec<SavedPart>>,
    /// Input files the source left out.
    pub skipped_files: Vec<SkippedFile>,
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
            part: None,
            saved: None,
            skipped_files: Vec::new(),
        }
    }

    /// Saves each part's accumulators (for [`Collector::save`]) instead of merging them.
    pub fn save_parts(&mut self) {
        self.saved = Some(Vec::new());
    }

    /// Ends the part being filled: its accumulators are merged into the job's (or saved).
    fn close_part(&mut self, s: &Schedule) -> Result<(), FrameworkError> {
        let Some((part, accumulators)) = self.part.take() else {
            return Ok(());
        };
        if let Some(saved) = &mut self.saved {
            let mut bytes = Vec::with_capacity(accumulators.len());
            for (m, acc) in s.end_modules.iter().zip(&accumulators) {
                bytes.push(match (&m.kind, acc) {
                    (EndKind::Analyzer(a), Some(acc)) => {
                        Some(a.save(acc.as_ref()).map_err(|e| end_module_error(m, e))?)
                    }
                    _ => None,
                });
            }
            saved.push(SavedPart {
                part,
                accumulators: bytes,
            });
            return Ok(());
        }
        for (i, acc) in accumulators.into_iter().enumerate() {
            self.merge_into_job(s, i, acc);
        }
        Ok(())
    }

    /// Merges one part's accumulator of end module `i` into the job's.
    fn merge_into_job(&mut self, s: &Schedule, i: usize, acc: Option<Box<dyn Any + Send>>) {
        let (EndKind::Analyzer(a), Some(acc)) = (&s.end_modules[i].kind, acc) else {
            return;
        };
        match &mut self.accumulators[i] {
            Some(total) => a.merge(total.as_mut(), acc),
            slot @ None => *slot = Some(acc),
        }
    }

    /// Takes in the next batch in input order; returns its number of events.
    pub fn absorb(
        &mut self,
        s: &Schedule,
        p: Processed,
        outputs: &mut [Box<dyn Output>],
    ) -> Result<u64, FrameworkError> {
        if self.part.as_ref().is_some_and(|(part, _)| *part != p.part) {
            self.close_part(s)?;
        }
        let part = &mut self
            .part
            .get_or_insert_with(|| (p.part, (0..s.end_modules.len()).map(|_| None).collect()))
            .1;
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
                (EndKind::Analyzer(a), _, Some(acc)) => match &mut part[i] {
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

    /// What a shard saves: counters, timings, its parts' accumulators and its outputs' files
    /// (`outputs`, per end module).
    pub fn save(
        mut self,
        s: &Schedule,
        wall_seconds: f64,
        outputs: Vec<Vec<PathBuf>>,
    ) -> Result<ShardState, FrameworkError> {
        self.close_part(s)?;
        Ok(ShardState {
            events: self.events,
            skipped: self.skipped,
            steps: self.steps,
            paths: self.paths,
            end_events: self.end_events,
            timing: self.timing.iter().map(TimingTotal::state).collect(),
            source: self.source.state(),
            wall_seconds,
            parts: self.saved.unwrap_or_default(),
            outputs,
            skipped_files: self.skipped_files,
        })
    }

    /// What the shards, in order, gathered together: counters summed, timing histograms
    /// merged, and every part's accumulators merged in part order, as one job merges them.
    pub fn from_states<'a>(
        s: &Schedule,
        states: impl IntoIterator<Item = &'a ShardState>,
    ) -> Result<Self, FrameworkError> {
        let mut c = Collector::new(s);
        let mut last_part = None;
        for (k, st) in states.into_iter().enumerate() {
            let fits = st.steps.len() == c.steps.len()
                && st
                    .steps
                    .iter()
                    .zip(&c.steps)
                    .all(|(a, b)| a.len() == b.len())
                && st.end_events.len() == c.end_events.len()
                && st.timing.len() == c.timing.len()
                && st
                    .parts
                    .iter()
                    .all(|p| p.accumulators.len() == c.end_events.len());
            if !fits {
                return Err(FrameworkError::Io(format!(
                    "shard {} was run with other paths or modules than this config has",
                    k + 1
                )));
            }
            c.events += st.events;
            c.skipped += st.skipped;
            for (total, shard) in c.steps.iter_mut().zip(&st.steps) {
                total.iter_mut().zip(shard).for_each(|(t, b)| t.add(*b));
            }
            c.paths
                .iter_mut()
                .zip(&st.paths)
                .for_each(|(t, b)| t.add(*b));
            c.end_events
                .iter_mut()
                .zip(&st.end_events)
                .for_each(|(t, b)| *t += b);
            c.timing
                .iter_mut()
                .zip(&st.timing)
                .for_each(|(t, b)| t.add_state(b));
            c.source.add_state(&st.source);
            // Every shard's source saw the same files.
            for f in &st.skipped_files {
                if !c.skipped_files.contains(f) {
                    c.skipped_files.push(f.clone());
                }
            }
            for part in &st.parts {
                if last_part.is_some_and(|last| part.part <= last) {
                    return Err(FrameworkError::Io(format!(
                        "shard {} holds part {} of the source, which an earlier shard holds too",
                        k + 1,
                        part.part
                    )));
                }
                last_part = Some(part.part);
                for (i, bytes) in part.accumulators.iter().enumerate() {
                    let m = &s.end_modules[i];
                    let acc = match (&m.kind, bytes) {
                        (EndKind::Analyzer(a), Some(bytes)) => {
                            Some(a.load(bytes).map_err(|e| end_module_error(m, e))?)
                        }
                        _ => None,
                    };
                    c.merge_into_job(s, i, acc);
                }
            }
        }
        Ok(c)
    }

    /// Lets every analyzer write its result; returns the files written.
    pub fn finish_analyzers(&mut self, s: &Schedule) -> Result<Vec<PathBuf>, FrameworkError> {
        self.close_part(s)?;
        let mut files = Vec::new();
        for (i, m) in s.end_modules.iter().enumerate() {
            if let EndKind::Analyzer(a) = &m.kind {
                let acc = self.accumulators[i]
                    .take()
                    .unwrap_or_else(|| a.new_accumulator());
                let written = a.finish(acc).map_err(|e| end_module_error(m, e))?;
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
            skipped_files: self.skipped_files.clone(),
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

/// An end module's error, without an event.
fn end_module_error(m: &EndModule, e: crate::error::ModuleError) -> FrameworkError {
    FrameworkError::Module {
        label: m.label.clone(),
        type_name: m.type_name.clone(),
        event: None,
        error: e,
    }
}
