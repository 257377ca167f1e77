//! Tests of validation and of the schedule, with small modules defined here.

use crate::column::{ColumnSpec, ProductSpec};
use crate::error::{FrameworkError, ModuleError};
use crate::executor::{RunOptions, run};
use crate::module::{BuildContext, Configurable, Filter, Output, PendingBatch, Producer, Source};
use crate::{Config, EventBatch, Job, Registry};
use arrow::array::{Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch};
use arrow::datatypes::{DataType, Field, Float64Type, Int64Type, Schema, SchemaRef};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};

static CALLS: Mutex<Option<HashMap<String, (u64, u64)>>> = Mutex::new(None);
static CAPTURED: Mutex<Option<HashMap<String, Vec<RecordBatch>>>> = Mutex::new(None);

fn calls(tag: &str) -> (u64, u64) {
    CALLS
        .lock()
        .unwrap()
        .as_ref()
        .and_then(|m| m.get(tag).copied())
        .unwrap_or_default()
}

fn captured(tag: &str) -> Vec<RecordBatch> {
    CAPTURED
        .lock()
        .unwrap()
        .as_mut()
        .and_then(|m| m.remove(tag))
        .unwrap_or_default()
}

#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct CountingParams {
    /// Number of events.
    events: u64,
}

/// Events numbered 0.. with x = event - 50.
struct Counting {
    next: u64,
    end: u64,
}

fn counting_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("event", DataType::Int64, false),
        Field::new("x", DataType::Float64, false),
    ]))
}

impl Configurable for Counting {
    const TYPE: &'static str = "Counting";
    const SUMMARY: &'static str = "test source";
    type Params = CountingParams;
    fn build(p: CountingParams, _: &BuildContext) -> Result<Self, ModuleError> {
        Ok(Counting {
            next: 0,
            end: p.events,
        })
    }
}

impl Source for Counting {
    fn schema(&self) -> SchemaRef {
        counting_schema()
    }
    fn total_events(&self) -> Option<u64> {
        Some(self.end)
    }
    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        let n = (self.end - self.next).min(max_rows as u64);
        if n == 0 {
            return Ok(None);
        }
        let first = self.next;
        self.next += n;
        Ok(Some(PendingBatch::deferred(n as usize, move || {
            let events: Vec<i64> = (first as i64..(first + n) as i64).collect();
            let x: Vec<f64> = events.iter().map(|&e| e as f64 - 50.0).collect();
            let columns: Vec<ArrayRef> = vec![
                Arc::new(Int64Array::from(events)),
                Arc::new(Float64Array::from(x)),
            ];
            Ok(RecordBatch::try_new(counting_schema(), columns)?)
        })))
    }
}

#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct ScaleParams {
    /// Column to read.
    input: String,
    /// Factor.
    #[serde(default = "two")]
    factor: f64,
    /// Key under which calls are counted.
    tag: String,
}
fn two() -> f64 {
    2.0
}

/// y = factor × input.
struct Scale {
    p: ScaleParams,
}

impl Configurable for Scale {
    const TYPE: &'static str = "Scale";
    const SUMMARY: &'static str = "test producer";
    type Params = ScaleParams;
    fn build(p: ScaleParams, _: &BuildContext) -> Result<Self, ModuleError> {
        Ok(Scale { p })
    }
}

impl Producer for Scale {
    fn consumes(&self) -> Vec<ColumnSpec> {
        vec![ColumnSpec::exact(&self.p.input, DataType::Float64)]
    }
    fn produces(&self) -> Vec<ProductSpec> {
        vec![ProductSpec::new("y", DataType::Float64)]
    }
    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let x = events.primitive::<Float64Type>(&self.p.input)?;
        let mut map = CALLS.lock().unwrap();
        let entry = map
            .get_or_insert_with(HashMap::new)
            .entry(self.p.tag.clone())
            .or_default();
        entry.0 += 1;
        entry.1 += x.len() as u64;
        Ok(vec![Arc::new(Float64Array::from_iter_values(
            x.iter().map(|v| v * self.p.factor),
        ))])
    }
}

/// Per tag: the threads that ran `PoolProbe`'s parallel loop, and the pool sizes it saw.
static POOL_SEEN: Mutex<Option<HashMap<String, (HashSet<String>, HashSet<usize>)>>> =
    Mutex::new(None);

#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct PoolProbeParams {
    /// Key under which the threads are recorded.
    tag: String,
}

/// A producer with its own parallel loop, as the jet producer, the ONNX runner and the mass
/// fits have: records which threads ran it.
struct PoolProbe {
    tag: String,
}

impl Configurable for PoolProbe {
    const TYPE: &'static str = "PoolProbe";
    const SUMMARY: &'static str = "test producer with a rayon loop";
    type Params = PoolProbeParams;
    fn build(p: PoolProbeParams, _: &BuildContext) -> Result<Self, ModuleError> {
        Ok(PoolProbe { tag: p.tag })
    }
}

impl Producer for PoolProbe {
    fn consumes(&self) -> Vec<ColumnSpec> {
        vec![ColumnSpec::exact("x", DataType::Float64)]
    }
    fn produces(&self) -> Vec<ProductSpec> {
        vec![ProductSpec::new("y", DataType::Float64)]
    }
    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        use rayon::prelude::*;
        let x = events.primitive::<Float64Type>("x")?;
        let (names, y): (Vec<String>, Vec<f64>) = x
            .par_iter()
            .map(|v| {
                let name = std::thread::current().name().unwrap_or("?").to_string();
                (name, v.sin())
            })
            .unzip();
        let mut seen = POOL_SEEN.lock().unwrap();
        let entry = seen
            .get_or_insert_with(HashMap::new)
            .entry(self.tag.clone())
            .or_default();
        entry.0.extend(names);
        entry.1.insert(rayon::current_num_threads());
        Ok(vec![Arc::new(Float64Array::from(y))])
    }
}

#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct AboveParams {
    /// Column to cut on.
    column: String,
    /// Threshold (exclusive).
    threshold: f64,
    /// Fail on this event number.
    #[serde(default)]
    fail_at: Option<i64>,
}

/// Passes events with column > threshold.
struct Above {
    p: AboveParams,
}

impl Configurable for Above {
    const TYPE: &'static str = "Above";
    const SUMMARY: &'static str = "test filter";
    type Params = AboveParams;
    fn build(p: AboveParams, _: &BuildContext) -> Result<Self, ModuleError> {
        Ok(Above { p })
    }
}

impl Filter for Above {
    fn consumes(&self) -> Vec<ColumnSpec> {
        vec![
            ColumnSpec::numeric(&self.p.column),
            ColumnSpec::exact("event", DataType::Int64),
        ]
    }
    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError> {
        let v = events.numeric_as_f64(&self.p.column)?;
        let ev = events.primitive::<Int64Type>("event")?;
        if let Some(row) = ev.iter().position(|&e| Some(e) == self.p.fail_at) {
            return Err(ModuleError::event(row, "deliberate failure"));
        }
        Ok((0..v.len())
            .map(|i| Some(v.is_valid(i) && v.value(i) > self.p.threshold))
            .collect())
    }
}

#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct CaptureParams {
    /// Key under which batches are kept.
    tag: String,
}

/// Keeps written batches in memory.
struct Capture {
    tag: String,
    batches: Vec<RecordBatch>,
}

impl Configurable for Capture {
    const TYPE: &'static str = "Capture";
    const SUMMARY: &'static str = "test output";
    type Params = CaptureParams;
    fn build(p: CaptureParams, _: &BuildContext) -> Result<Self, ModuleError> {
        Ok(Capture {
            tag: p.tag,
            batches: Vec::new(),
        })
    }
}

impl Output for Capture {
    fn open(&mut self, _: SchemaRef) -> Result<(), ModuleError> {
        Ok(())
    }
    fn write(&mut self, batch: &RecordBatch) -> Result<(), ModuleError> {
        self.batches.push(batch.clone());
        Ok(())
    }
    fn commit(&mut self) -> Result<Vec<std::path::PathBuf>, ModuleError> {
        CAPTURED
            .lock()
            .unwrap()
            .get_or_insert_with(HashMap::new)
            .insert(self.tag.clone(), std::mem::take(&mut self.batches));
        Ok(Vec::new())
    }
    fn abort(&mut self) {}
}

fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_source::<Counting>();
    r.add_producer::<Scale>();
    r.add_producer::<PoolProbe>();
    r.add_filter::<Above>();
    r.add_output::<Capture>();
    r
}

fn build(text: &str) -> Result<Job, FrameworkError> {
    let out = std::env::temp_dir().join(format!("hh4b-job-test-{}", std::process::id()));
    Job::build(Config::from_toml_str(text)?, &registry(), out)
}

fn errors(text: &str) -> Vec<String> {
    match build(text) {
        Err(FrameworkError::Config(e)) => e.iter().map(|e| e.to_string()).collect(),
        Err(other) => vec![other.to_string()],
        Ok(_) => Vec::new(),
    }
}

const HEAD: &str =
    "[process]\nname = 't'\nbatch_size = 16\n[source]\ntype = 'Counting'\nevents = 100\n";

#[test]
fn all_problems_are_reported_with_labels() {
    let text = format!(
        "{HEAD}[modules.s]\ntype = 'Scale'\ninput = 'x'\ntag = 'v'\nfactr = 3.0\n\
         [modules.j]\ntype = 'AntiKtt'\n\
         [modules.f]\ntype = 'Above'\ncolumn = 'nobody.y'\nthreshold = 0.0\n\
         [paths]\np = ['f']\n"
    );
    let e = errors(&text);
    assert!(
        e.contains(
            &"module 's' (Scale): unknown parameter 'factr' (did you mean 'factor'?)".to_string()
        ),
        "{e:?}"
    );
    assert!(
        e.contains(&"module 'j' (AntiKtt): unknown module type 'AntiKtt'".to_string()),
        "{e:?}"
    );
    assert!(e.iter().any(|m| m.starts_with("module 'f' (Above): consumes column 'nobody.y', which neither")), "{e:?}");
    assert_eq!(e.len(), 3, "{e:?}");
}

/// The products of a module that failed to build are not known: asking for one is not a
/// second problem, while a column nobody produces still is.
#[test]
fn columns_of_a_module_that_failed_to_build_are_not_reported_twice() {
    let text = format!(
        "{HEAD}[modules.s]\ntype = 'Scale'\ninput = 'x'\ntag = 'v'\nfactr = 3.0\n\
         [modules.f]\ntype = 'Above'\ncolumn = 's.y'\nthreshold = 0.0\n\
         [modules.out]\ntype = 'Capture'\ntag = 'u'\ncolumns = ['x', 's.*', 'nobody.z']\n\
         [paths]\np = ['f']\n[endpaths]\ne = ['out']\n"
    );
    let e = errors(&text);
    assert!(
        e.iter().any(|m| m.contains("unknown parameter 'factr'")),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|m| m.contains("columns: 'nobody.z' matches no column")),
        "{e:?}"
    );
    assert_eq!(e.len(), 2, "{e:?}");
}

#[test]
fn wrong_types_cycles_and_misplaced_modules_are_refused() {
    let text = format!(
        "{HEAD}[modules.a]\ntype = 'Scale'\ninput = 'b.y'\ntag = 'a'\n\
         [modules.b]\ntype = 'Scale'\ninput = 'a.y'\ntag = 'b'\n\
         [modules.e]\ntype = 'Scale'\ninput = 'event'\ntag = 'e'\n\
         [modules.f]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 0.0\n\
         [modules.o]\ntype = 'Capture'\ntag = 'o'\nselect_events = ['pp']\n\
         [paths]\np = ['a', 'b', 'o']\n[endpaths]\ne = ['f', 'o']\n"
    );
    let e = errors(&text);
    let has = |s: &str| e.iter().any(|m| m.contains(s));
    assert!(
        has("module 'e' (Scale): consumes column 'event' as Float64, but it is Int64"),
        "{e:?}"
    );
    assert!(has("producers depend on each other in a cycle"), "{e:?}");
    assert!(
        has("path 'p': 'o' is an output: put it on an end path"),
        "{e:?}"
    );
    assert!(
        has("endpath 'e': 'f' is a filter: filters cannot run on end paths"),
        "{e:?}"
    );
    assert!(
        has("select_events: no path 'pp' (did you mean 'p'?)"),
        "{e:?}"
    );
}

#[test]
fn paths_that_order_shared_modules_differently_are_refused() {
    let text = format!(
        "{HEAD}[modules.f]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 0.0\n\
         [modules.g]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 10.0\n\
         [paths]\np = ['f', 'g']\nq = ['g', 'f']\n"
    );
    assert!(
        errors(&text)
            .iter()
            .any(|m| m.contains("paths order modules inconsistently"))
    );
}

#[test]
fn a_shared_producer_runs_once_per_batch_for_the_union_of_needed_events() {
    let text = format!(
        "{HEAD}[modules.pos]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 0.0\n\
         [modules.big]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 40.0\n\
         [modules.s]\ntype = 'Scale'\ninput = 'x'\ntag = 'shared'\n\
         [modules.cut]\ntype = 'Above'\ncolumn = 's.y'\nthreshold = 60.0\n\
         [modules.o]\ntype = 'Capture'\ntag = 'shared'\nselect_events = ['a', 'b']\ncolumns = ['event', 's.y', 'path.*']\n\
         [paths]\na = ['pos', 's', 'cut']\nb = ['big', 's']\n[endpaths]\ne = ['o']\n"
    );
    let summary = run(
        build(&text).unwrap(),
        &RunOptions {
            no_report_files: true,
            ..Default::default()
        },
    )
    .unwrap();
    // x = event - 50: events 51..99 are positive; the producer never sees the others.
    assert_eq!(
        calls("shared"),
        (4, 49),
        "one call for each batch holding needed events"
    );
    let a = &summary.trig.paths[0];
    assert_eq!((a.visited, a.passed, a.failed), (100, 19, 81));
    assert_eq!(a.modules[2].visited, 49);
    assert_eq!(summary.trig.paths[1].passed, 9);
    let rows: Vec<RecordBatch> = captured("shared");
    let total: usize = rows.iter().map(|b| b.num_rows()).sum();
    assert_eq!(total, 19);
    let first = &rows[0];
    assert_eq!(first.schema().field(2).name(), "path.a");
    let y = first
        .column(1)
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap();
    assert!(y.iter().all(|v| v.is_some_and(|v| v > 60.0)));
}

#[test]
fn errors_on_one_event_name_it_or_skip_it() {
    let body = "[modules.f]\ntype = 'Above'\ncolumn = 'x'\nthreshold = 0.0\nfail_at = 77\n\
                [modules.o]\ntype = 'Capture'\ntag = 'skip'\nselect_events = ['p']\n[paths]\np = ['f']\n[endpaths]\ne = ['o']\n";
    let err = run(
        build(&format!("{HEAD}{body}")).unwrap(),
        &RunOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "module 'f' (Above), event 77: deliberate failure"
    );
    let skip = format!(
        "{}{body}",
        HEAD.replace(
            "batch_size = 16",
            "batch_size = 16\non_error = 'skip_event'"
        )
    );
    let summary = run(
        build(&skip).unwrap(),
        &RunOptions {
            no_report_files: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(summary.trig.events_skipped, 1);
    let p = &summary.trig.paths[0];
    assert_eq!((p.passed, p.errors, p.modules[0].errors), (48, 1, 1));
    let written: usize = captured("skip").iter().map(|b| b.num_rows()).sum();
    assert_eq!(written, 48);
}

#[test]
fn outputs_are_the_same_for_any_thread_count() {
    let mut results = Vec::new();
    for threads in [1, 3] {
        let text = format!(
            "[process]\nname = 't'\nbatch_size = 7\nthreads = {threads}\n[source]\ntype = 'Counting'\nevents = 1000\n\
             [modules.s]\ntype = 'Scale'\ninput = 'x'\ntag = 't{threads}'\n\
             [modules.f]\ntype = 'Above'\ncolumn = 's.y'\nthreshold = 0.0\n\
             [modules.o]\ntype = 'Capture'\ntag = 'threads{threads}'\nselect_events = ['p']\n\
             [paths]\np = ['s', 'f']\n[endpaths]\ne = ['o']\n"
        );
        run(
            build(&text).unwrap(),
            &RunOptions {
                no_report_files: true,
                ..Default::default()
            },
        )
        .unwrap();
        results.push(captured(&format!("threads{threads}")));
    }
    assert_eq!(results[0], results[1]);
    assert_eq!(results[0].iter().map(|b| b.num_rows()).sum::<usize>(), 949);
}

/// `threads` is the job's cores: a module's own parallel loop runs on the job's pool of that
/// many threads, never on rayon's global pool (one thread per core of the machine).
#[test]
fn modules_parallel_loops_run_on_the_jobs_threads() {
    for threads in [1, 2] {
        let tag = format!("pool{threads}");
        let text = format!(
            "[process]\nname = 't'\nbatch_size = 50\nthreads = {threads}\n\
             [source]\ntype = 'Counting'\nevents = 2000\n\
             [modules.probe]\ntype = 'PoolProbe'\ntag = '{tag}'\n\
             [paths]\np = ['probe']\n"
        );
        let options = RunOptions {
            no_report_files: true,
            ..Default::default()
        };
        run(build(&text).unwrap(), &options).unwrap();
        let seen = POOL_SEEN
            .lock()
            .unwrap()
            .as_mut()
            .unwrap()
            .remove(&tag)
            .unwrap();
        let (names, sizes) = seen;
        assert_eq!(sizes, HashSet::from([threads]), "{names:?}");
        assert!(
            names.iter().all(|n| n.starts_with("hh4b-worker-")) && names.len() <= threads,
            "{names:?}"
        );
    }
}
