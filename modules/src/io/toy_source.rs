//! `ToySource`: toy events from the built-in generator (`hh4b-toygen`), generated in
//! parallel by the worker threads; an event depends only on (seed, process, event number).

use hh4b_framework::arrow::datatypes::SchemaRef;
use hh4b_framework::error::did_you_mean;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use hh4b_toygen::{Generator, PartonFilter, Process};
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
    /// Generated events per part of a sample: the unit a job is split into shards by
    /// (`hh4b run --shard I/N`); batches restart at each part's first event.
    #[serde(default = "default_part_events")]
    pub part_events: u64,
}

fn default_part_events() -> u64 {
    65536
}

/// One process of a several-process [`ToySource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToySample {
    /// Process name, as `process`.
    pub process: String,
    /// Number of events of this process, generated (before `min_parton_ht` and
    /// `min_leading_parton_pt`).
    pub events: u64,
    /// Generator-level filter (GeV): keep only the events whose parton-level HT (the scalar
    /// pT sum of the partons with pT > 20 GeV and |eta| < 3, before fragmentation) is at
    /// least this. It costs only the hard process for a rejected event, so a rare corner (the
    /// multijet events that pass a four-jet trigger) gets many more events for the same time.
    /// The `events` generated stay the sample's N_gen: the samples file weighs each kept event
    /// by sigma L / N_gen. Event numbers keep their gaps; a job's event count is of the kept.
    #[serde(default)]
    pub min_parton_ht: Option<f64>,
    /// Generator-level filter (GeV): keep only the events whose leading, second, ... parton
    /// (of those `min_parton_ht` counts) has at least this pT, as the paper's multijet samples
    /// require four generator-level jets above (70, 50, 35, 35) GeV. With `min_parton_ht`, an
    /// event must pass both; `events` stays the generated count as for `min_parton_ht`.
    #[serde(default)]
    pub min_leading_parton_pt: Vec<f64>,
}

fn default_seed() -> u64 {
    1
}

/// One part of a process's events ([`Source::parts`]): a generator, the event numbers still
/// to hand out and the generator-level filter.
struct Stretch {
    generator: Arc<Generator>,
    /// What errors call its events (`toy qcd events, seed 11`).
    label: Arc<str>,
    /// The event numbers it generates (before the filter).
    generated: u64,
    next: u64,
    end: u64,
    /// The generator-level filter, if any.
    filter: Option<Arc<PartonFilter>>,
}

impl Stretch {
    /// Up to `max_rows` of the next event numbers that pass the filter.
    fn next_kept(&mut self, filter: &PartonFilter, max_rows: usize) -> Vec<u64> {
        let mut kept = Vec::with_capacity(max_rows);
        while kept.len() < max_rows && self.next < self.end {
            if filter.accepts(&self.generator, self.next) {
                kept.push(self.next);
            }
            self.next += 1;
        }
        kept
    }
}

/// Generates toy events, one process after the other.
pub struct ToySource {
    /// Every sample's parts, in order.
    stretches: Vec<Stretch>,
    /// The part now being handed out.
    current: usize,
    /// One past the last part to hand out.
    end: usize,
}

/// Reads a process name, suggesting the nearest on a typo.
pub fn parse_process(name: &str) -> Result<Process, ModuleError> {
    name.parse::<Process>().map_err(|_| {
        let names: Vec<&str> = Process::all().iter().map(|p| p.name()).collect();
        ModuleError::config(format!(
            "unknown process '{name}'{} (known: {})",
            did_you_mean(name, names.iter().copied()),
            names.join(", ")
        ))
    })
}

/// A sample's generator-level filter, its thresholds checked; `None` when it keeps all.
fn parton_filter(s: &ToySample) -> Result<Option<Arc<PartonFilter>>, ModuleError> {
    let thresholds = s.min_parton_ht.iter().map(|ht| ("min_parton_ht", *ht));
    let leading = s
        .min_leading_parton_pt
        .iter()
        .map(|pt| ("min_leading_parton_pt", *pt));
    if let Some((name, bad)) = thresholds
        .chain(leading)
        .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
    {
        return Err(ModuleError::config(format!(
            "sample '{}': {name} = {bad} must be a finite number of GeV, at least 0",
            s.process
        )));
    }
    let filter = PartonFilter {
        min_ht: s.min_parton_ht,
        min_leading_pt: s.min_leading_parton_pt.clone(),
    };
    Ok((!filter.keeps_all()).then(|| Arc::new(filter)))
}

impl Configurable for ToySource {
    const TYPE: &'static str = "ToySource";
    const SUMMARY: &'static str =
        "Generates toy PUPPI-particle events (hh4b, h1h2, zz4b, zh4b, qcd, ttbar) in parallel";
    type Params = ToySourceParams;

    fn build(p: ToySourceParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let samples = match (p.process, p.events, p.samples.is_empty()) {
            (Some(process), Some(events), true) => vec![ToySample {
                process,
                events,
                min_parton_ht: None,
                min_leading_parton_pt: Vec::new(),
            }],
            (None, None, false) => p.samples,
            _ => {
                return Err(ModuleError::config(
                    "give either `process` and `events`, or `samples` (a list of { process, events })",
                ));
            }
        };
        if p.part_events == 0 {
            return Err(ModuleError::config("part_events must be at least 1"));
        }
        let mut stretches: Vec<Stretch> = Vec::new();
        for s in &samples {
            let process = parse_process(&s.process)?;
            if stretches.iter().any(|t| t.generator.process() == process) {
                return Err(ModuleError::config(format!(
                    "process '{}' is listed twice in samples",
                    s.process
                )));
            }
            let end = p
                .first_event
                .checked_add(s.events)
                .filter(|&e| e <= i64::MAX as u64)
                .ok_or_else(|| {
                    ModuleError::config("first_event + events does not fit a 64-bit event number")
                })?;
            let filter = parton_filter(s)?;
            let generator = Arc::new(Generator::new(process, p.seed));
            let label: Arc<str> = format!("toy {} events, seed {}", s.process, p.seed).into();
            let mut next = p.first_event;
            while next < end {
                let part_end = end.min(next.saturating_add(p.part_events));
                stretches.push(Stretch {
                    generator: generator.clone(),
                    label: label.clone(),
                    generated: part_end - next,
                    next,
                    end: part_end,
                    filter: filter.clone(),
                });
                next = part_end;
            }
        }
        Ok(ToySource {
            end: stretches.len(),
            stretches,
            current: 0,
        })
    }
}

impl Source for ToySource {
    fn schema(&self) -> SchemaRef {
        Generator::schema()
    }

    /// A filtered sample's kept events are known only once generated.
    fn total_events(&self) -> Option<u64> {
        self.stretches[self.current..self.end]
            .iter()
            .map(|s| s.filter.is_none().then_some(s.generated))
            .sum()
    }

    /// Each sample in blocks of `part_events` generated events.
    fn parts(&self) -> Option<Vec<u64>> {
        Some(self.stretches.iter().map(|s| s.generated).collect())
    }

    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        (self.current, self.end) = (parts.start, parts.end);
        Ok(())
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        // A batch never spans two parts (so never two processes).
        while self.current < self.end {
            let part = self.current;
            let stretch = &mut self.stretches[part];
            if let Some(filter) = stretch.filter.clone() {
                let kept = stretch.next_kept(&filter, max_rows);
                if kept.is_empty() {
                    self.current += 1;
                    continue;
                }
                let (generator, label) = (stretch.generator.clone(), stretch.label.clone());
                let batch = PendingBatch::deferred(kept.len(), move || {
                    generator.generate_events(&kept).map_err(ModuleError::batch)
                });
                return Ok(Some(batch.in_part(part).from_input(label, None)));
            }
            let rows = (stretch.end - stretch.next).min(max_rows as u64) as usize;
            if rows == 0 {
                self.current += 1;
                continue;
            }
            let (generator, first) = (stretch.generator.clone(), stretch.next);
            let label = stretch.label.clone();
            stretch.next += rows as u64;
            let batch = PendingBatch::deferred(rows, move || {
                generator
                    .generate_batch(first, rows)
                    .map_err(ModuleError::batch)
            });
            return Ok(Some(batch.in_part(part).from_input(label, None)));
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

    /// (part, first event number, rows) of every batch of `source`.
    fn parts_read(mut source: ToySource, max_rows: usize) -> Vec<(usize, i64, usize)> {
        let mut out = Vec::new();
        while let Some(pending) = source.next_batch(max_rows).unwrap() {
            let part = pending.part();
            let b = pending.materialize().unwrap();
            let event = b
                .column_by_name("event")
                .unwrap()
                .as_primitive::<Int64Type>();
            out.push((part, event.value(0), b.num_rows()));
        }
        out
    }

    #[test]
    fn parts_split_each_sample_and_shards_read_them_as_the_whole_job_does() {
        let params = "part_events = 5\nsamples = [{ process = 'hh4b', events = 12 }, \
                      { process = 'qcd', events = 30, min_parton_ht = 200.0 }]";
        let source: ToySource = configure(params).unwrap();
        assert_eq!(source.parts(), Some(vec![5, 5, 2, 5, 5, 5, 5, 5, 5]));
        let whole = parts_read(source, 4);
        assert_eq!(&whole[..4], &[(0, 0, 4), (0, 4, 1), (1, 5, 4), (1, 9, 1)]);
        let mut pieces = Vec::new();
        for range in [0..2, 2..6, 6..9] {
            let mut source: ToySource = configure(params).unwrap();
            source.keep_parts(range).unwrap();
            pieces.extend(parts_read(source, 4));
        }
        assert_eq!(pieces, whole);
        let mut source: ToySource = configure(params).unwrap();
        let first = source.next_batch(4).unwrap().unwrap();
        assert_eq!(
            first.origin().unwrap().describe(2),
            "toy hh4b events, seed 1"
        );
        let refusal = refused::<ToySource>("process = 'qcd'\nevents = 3\npart_events = 0");
        assert!(
            refusal.iter().any(|m| m.contains("part_events")),
            "{refusal:?}"
        );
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
    fn a_filtered_sample_keeps_exactly_the_events_above_both_thresholds() {
        let generator = Generator::new(Process::Qcd, 3);
        let above_ht = |e: &u64| generator.parton_pts(*e).iter().sum::<f64>() >= 250.0;
        let leading = |e: &u64| {
            let pts = generator.parton_pts(*e);
            pts.len() >= 2 && pts[0] >= 120.0 && pts[1] >= 80.0
        };
        let expect: Vec<u64> = (0..400).filter(|e| above_ht(e) && leading(e)).collect();
        let ht_alone = (0..400).filter(above_ht).count();
        assert!(
            !expect.is_empty() && expect.len() < ht_alone && ht_alone < 200,
            "each filter keeps some, not most: {} of {ht_alone}",
            expect.len()
        );
        let mut source: ToySource = configure(
            "seed = 3\nsamples = [{ process = 'qcd', events = 400, min_parton_ht = 250.0, min_leading_parton_pt = [120.0, 80.0] }, { process = 'hh4b', events = 2 }]",
        )
        .unwrap();
        assert_eq!(
            source.total_events(),
            None,
            "kept events are known only at the end"
        );
        let (mut kept, mut hh4b) = (Vec::new(), 0);
        while let Some(pending) = source.next_batch(16).unwrap() {
            let b = pending.materialize().unwrap();
            let event = b
                .column_by_name("event")
                .unwrap()
                .as_primitive::<Int64Type>();
            if b.column_by_name("process")
                .unwrap()
                .as_string::<i32>()
                .value(0)
                == "qcd"
            {
                kept.extend(event.values().iter().map(|&e| e as u64));
            } else {
                hh4b += b.num_rows();
            }
        }
        assert_eq!(kept, expect);
        assert_eq!(hh4b, 2, "the next sample follows");
        // a kept event is the same event as unfiltered
        let one = generator.generate_batch(expect[0], 1).unwrap();
        assert_eq!(generator.generate_events(&expect[..1]).unwrap(), one);
    }

    #[test]
    fn a_filter_threshold_must_be_a_number_of_gev() {
        for bad in ["-1.0", "nan", "inf"] {
            let e = refused::<ToySource>(&format!(
                "samples = [{{ process = 'qcd', events = 1, min_parton_ht = {bad} }}]"
            ));
            assert!(e[0].contains("sample 'qcd': min_parton_ht"), "{e:?}");
            let e = refused::<ToySource>(&format!(
                "samples = [{{ process = 'qcd', events = 1, min_leading_parton_pt = [50.0, {bad}] }}]"
            ));
            assert!(
                e[0].contains("sample 'qcd': min_leading_parton_pt = "),
                "{e:?}"
            );
        }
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
