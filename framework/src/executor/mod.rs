//! The streaming executor.
//!
//! A reader thread asks the source for batches and hands them to a bounded channel; each batch
//! is decoded and processed by a job on the job's thread pool (`threads` cores, shared with
//! the modules' own parallel loops); the calling thread receives the processed batches,
//! puts them back in input order, writes outputs and merges accumulators and counters.
//! A fixed number of batches is in flight at any time, so memory does not grow with the
//! input, and everything order-dependent happens in input order, so the outputs are the same
//! for any number of threads.

mod batch;
mod collect;
mod merge;
mod state;
mod stats;

pub use merge::{ShardInput, merge};
pub use state::ShardState;

use crate::atomic_file::write_atomic;
use crate::batch::EventBatch;
use crate::error::{FrameworkError, ModuleError};
use crate::job::Job;
use crate::module::{PendingBatch, Source};
use crate::report::{TimeReport, TrigReport};
use crate::schedule::{EndKind, Schedule};
use batch::{BatchRun, Processed};
use collect::Collector;
use crossbeam_channel::{Receiver, Sender, bounded, select, unbounded};
use stats::Timing;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How to run a job.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Show a progress bar (only honoured on a terminal).
    pub progress: bool,
    /// Do not write `trig_report.json` and `time_report.json` (for one-off jobs such as
    /// `hh4b generate`).
    pub no_report_files: bool,
    /// Run only this shard of the source's events, and save what the analyzers accumulated
    /// ([`RunSummary::shard_state`]) instead of letting them write their results.
    pub shard: Option<crate::shard::Shard>,
}

/// What a finished job leaves behind.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The cut-flow.
    pub trig: TrigReport,
    /// The timing.
    pub time: TimeReport,
    /// Every file written: outputs, analyzer results and the two reports.
    pub files: Vec<PathBuf>,
    /// For a shard: what `hh4b merge` needs of it besides its files.
    pub shard_state: Option<ShardState>,
}

/// A batch on its way from the reader to a worker.
struct Work {
    index: u64,
    first_event: u64,
    pending: PendingBatch,
    /// Time the reader spent on it.
    read: std::time::Duration,
}

type Done = (u64, Result<Processed, FrameworkError>);

/// What the in-order stage hears next: a batch to start (`None`: the reader is done), or a
/// finished batch (`None`: every job and the reader are done).
enum Message {
    Start(Option<Work>),
    Finished(Option<Done>),
}

/// Runs a job to the end; on failure, outputs are removed and the first error is returned.
pub fn run(job: Job, options: &RunOptions) -> Result<RunSummary, FrameworkError> {
    let Job {
        schedule,
        mut source,
        mut outputs,
        out_dir,
        ..
    } = job;
    if let Some(shard) = options.shard {
        keep_shard(&schedule, source.as_mut(), shard)?;
    }
    let threads = match schedule.process.threads {
        0 => available_cores(),
        n => n,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("hh4b-worker-{i}"))
        .build()
        .map_err(|e| FrameworkError::Io(format!("cannot start {threads} worker threads: {e}")))?;
    std::fs::create_dir_all(&out_dir).map_err(|e| {
        FrameworkError::Io(format!(
            "cannot create output directory {}: {e}",
            out_dir.display()
        ))
    })?;
    for m in &schedule.end_modules {
        if let EndKind::Output(i, schema) = &m.kind {
            if let Err(e) = outputs[*i].open(schema.clone()) {
                outputs.iter_mut().for_each(|o| o.abort());
                return Err(FrameworkError::Module {
                    label: m.label.clone(),
                    type_name: m.type_name.clone(),
                    event: None,
                    error: e,
                });
            }
        }
    }
    let total = match (source.total_events(), schedule.process.max_events) {
        (Some(t), Some(m)) => Some(t.min(m)),
        (t, m) => t.or(m),
    };
    let progress = crate::progress::Progress::new(options.progress, total);
    let start = Instant::now();
    let mut collector = Collector::new(&schedule);
    collector.skipped_files = source.skipped_files();
    if options.shard.is_some() {
        collector.save_parts();
    }
    let result = stream(
        &schedule,
        source,
        &pool,
        &mut collector,
        &mut outputs,
        &progress,
    );
    progress.finish();
    let wall = start.elapsed().as_secs_f64();
    if let Err(e) = result {
        outputs.iter_mut().for_each(|o| o.abort());
        return Err(e);
    }
    let written = commit_outputs(&schedule, &mut outputs)?;
    let mut files: Vec<PathBuf> = written.iter().flatten().cloned().collect();
    let (trig, time) = collector.reports(&schedule, wall, threads);
    let shard_state = match options.shard {
        Some(_) => {
            let relative = written
                .iter()
                .map(|w| w.iter().map(|f| relative_to(f, &out_dir)).collect())
                .collect();
            Some(collector.save(&schedule, wall, relative)?)
        }
        // The end of the job's own parallel loops run on the job's cores too.
        None => {
            files.extend(pool.install(|| collector.finish_analyzers(&schedule))?);
            None
        }
    };
    let mut summary = RunSummary {
        trig,
        time,
        files,
        shard_state,
    };
    if !options.no_report_files {
        write_reports(&out_dir, &mut summary)?;
    }
    Ok(summary)
}

/// Restricts the source to the parts of one shard.
fn keep_shard(
    schedule: &Schedule,
    source: &mut dyn Source,
    shard: crate::shard::Shard,
) -> Result<(), FrameworkError> {
    let source_error = |e: ModuleError| FrameworkError::Source {
        type_name: schedule.source_label.clone(),
        error: e,
    };
    if schedule.process.max_events.is_some() {
        return Err(source_error(ModuleError::batch(
            "max_events and --shard do not go together: a shard's share of the first N events \
             is not known before they are read (make the source smaller instead)",
        )));
    }
    let parts = source.parts().ok_or_else(|| {
        source_error(ModuleError::batch(format!(
            "{} cannot be split into shards",
            source.origin()
        )))
    })?;
    source.keep_parts(shard.parts(&parts)).map_err(source_error)
}

/// Commits every output; per end module, the files it wrote (none for an analyzer).
fn commit_outputs(
    schedule: &Schedule,
    outputs: &mut [Box<dyn crate::module::Output>],
) -> Result<Vec<Vec<PathBuf>>, FrameworkError> {
    let mut written = Vec::with_capacity(schedule.end_modules.len());
    for m in &schedule.end_modules {
        written.push(match &m.kind {
            EndKind::Output(i, _) => outputs[*i].commit().map_err(|e| FrameworkError::Module {
                label: m.label.clone(),
                type_name: m.type_name.clone(),
                event: None,
                error: e,
            })?,
            EndKind::Analyzer(_) => Vec::new(),
        });
    }
    Ok(written)
}

/// `path` relative to `dir` (where outputs write; as it is if outside).
fn relative_to(path: &std::path::Path, dir: &std::path::Path) -> PathBuf {
    path.strip_prefix(dir).unwrap_or(path).to_path_buf()
}

/// Writes `trig_report.json` and `time_report.json` into `out_dir`.
fn write_reports(
    out_dir: &std::path::Path,
    summary: &mut RunSummary,
) -> Result<(), FrameworkError> {
    let (trig, time) = (&summary.trig, &summary.time);
    for (name, json) in [
        ("trig_report.json", serde_json::to_vec_pretty(&trig)),
        ("time_report.json", serde_json::to_vec_pretty(&time)),
    ] {
        let json = json.map_err(|e| FrameworkError::Io(e.to_string()))?;
        let path = out_dir.join(name);
        let written = write_atomic(&path, &json)
            .map_err(|e| FrameworkError::Io(format!("cannot write {}: {e}", path.display())))?;
        summary.files.push(written);
    }
    Ok(())
}

/// The event loop: a reader thread, one pool job per batch, and the in-order stage on the
/// calling thread.
///
/// The pool is the job's cores: each batch is processed by a job on it, and a module's own
/// parallel loop (`par_iter` in jet clustering, inference, the mass fits) runs on the same
/// threads, so `threads = 1` means one core, not one worker plus every core of the machine.
/// Jobs are per batch, never long-running loops, so a pool thread that waits inside a
/// module's parallel loop may safely take up another batch meanwhile.
fn stream(
    schedule: &Schedule,
    source: Box<dyn Source>,
    pool: &rayon::ThreadPool,
    collector: &mut Collector,
    outputs: &mut [Box<dyn crate::module::Output>],
    progress: &crate::progress::Progress,
) -> Result<(), FrameworkError> {
    let in_flight = 2 * pool.current_num_threads() + 2;
    let cancel = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let (work_tx, work_rx) = bounded::<Work>(in_flight);
        let (done_tx, done_rx) = unbounded::<Done>();
        let (token_tx, token_rx) = bounded::<()>(in_flight);
        for _ in 0..in_flight {
            let _ = token_tx.send(());
        }
        let reader_done = done_tx.clone();
        let cancel = &cancel;
        scope.spawn(move || read(schedule, source, work_tx, token_rx, reader_done, cancel));
        let outcome = pool.in_place_scope(|jobs| {
            // While the reader is open, batches to start and finished batches arrive together;
            // once it is done (its channel closes), the last job's sender closes `done`.
            let mut done_tx = Some(done_tx);
            let mut waiting: BTreeMap<u64, Result<Processed, FrameworkError>> = BTreeMap::new();
            let mut next = 0u64;
            loop {
                let message = match done_tx {
                    Some(_) => select! {
                        recv(work_rx) -> item => Message::Start(item.ok()),
                        recv(done_rx) -> done => Message::Finished(done.ok()),
                    },
                    None => Message::Finished(done_rx.recv().ok()),
                };
                match (message, &done_tx) {
                    (Message::Start(Some(item)), Some(tx)) => {
                        let tx = tx.clone();
                        jobs.spawn(move |_| {
                            let index = item.index;
                            let _ = tx.send((index, process(schedule, item)));
                        });
                    }
                    (Message::Start(_), _) => done_tx = None,
                    (Message::Finished(None), _) => return Ok(()),
                    (Message::Finished(Some((index, result))), _) => {
                        waiting.insert(index, result);
                        while let Some(result) = waiting.remove(&next) {
                            next += 1;
                            let _ = token_tx.send(());
                            let events =
                                result.and_then(|p| collector.absorb(schedule, p, outputs))?;
                            progress.advance(events);
                        }
                    }
                }
            }
        });
        // On an error the reader stops at its next batch; jobs in flight finish unheard.
        cancel.store(true, Ordering::Relaxed);
        drop(token_tx);
        outcome
    })
}

/// The reader thread: asks the source for batches while tokens allow.
fn read(
    schedule: &Schedule,
    mut source: Box<dyn Source>,
    work: Sender<Work>,
    tokens: Receiver<()>,
    done: Sender<Done>,
    cancel: &AtomicBool,
) {
    let batch_size = schedule.process.batch_size;
    let mut remaining = schedule.process.max_events.unwrap_or(u64::MAX);
    let mut index = 0u64;
    let mut first_event = 0u64;
    while remaining > 0 && !cancel.load(Ordering::Relaxed) {
        if tokens.recv().is_err() {
            return;
        }
        let want = (batch_size as u64).min(remaining) as usize;
        let start = Instant::now();
        let pending = match source.next_batch(want) {
            Ok(Some(p)) => p,
            Ok(None) => return,
            Err(e) => {
                let _ = done.send((
                    index,
                    Err(FrameworkError::Source {
                        type_name: schedule.source_label.clone(),
                        error: e,
                    }),
                ));
                return;
            }
        };
        let rows = pending.rows() as u64;
        if rows == 0 || rows > want as u64 {
            let e = ModuleError::batch(format!(
                "announced a batch of {rows} events when {want} were asked for"
            ));
            let _ = done.send((
                index,
                Err(FrameworkError::Source {
                    type_name: schedule.source_label.clone(),
                    error: e,
                }),
            ));
            return;
        }
        let read = start.elapsed();
        if work
            .send(Work {
                index,
                first_event,
                pending,
                read,
            })
            .is_err()
        {
            return;
        }
        index += 1;
        first_event += rows;
        remaining -= rows;
    }
}

/// The cores this process may use: its CPU affinity and cgroup quota
/// (`available_parallelism`), and at most `SLURM_CPUS_PER_TASK` inside a Slurm job.
pub fn available_cores() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let slurm = std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0);
    slurm.map_or(cores, |n| n.min(cores))
}

/// A batch's job: decode the batch, check it, run the paths.
fn process(schedule: &Schedule, work: Work) -> Result<Processed, FrameworkError> {
    let source_error = |e: ModuleError| FrameworkError::Source {
        type_name: schedule.source_label.clone(),
        error: e,
    };
    let start = Instant::now();
    let (part, origin) = (work.pending.part(), work.pending.origin().cloned());
    let record_batch = work.pending.materialize().map_err(source_error)?;
    check_schema(&schedule.source_schema, &record_batch).map_err(source_error)?;
    let mut timing = Timing::default();
    timing.record(work.read + start.elapsed(), record_batch.num_rows());
    let batch = EventBatch::from_record_batch(&record_batch);
    let mut processed = BatchRun::new(schedule, batch, work.first_event, origin, timing).run()?;
    processed.part = part;
    Ok(processed)
}

/// A batch must have the columns the source announced, with the same types.
fn check_schema(
    expected: &arrow::datatypes::Schema,
    batch: &arrow::array::RecordBatch,
) -> Result<(), ModuleError> {
    let found = batch.schema();
    if found.fields().len() != expected.fields().len() {
        return Err(ModuleError::batch(format!(
            "delivered {} columns where {} were announced",
            found.fields().len(),
            expected.fields().len()
        )));
    }
    for (e, f) in expected.fields().iter().zip(found.fields()) {
        if e.name() != f.name() || e.data_type() != f.data_type() {
            return Err(ModuleError::batch(format!(
                "delivered column '{}' ({}) where '{}' ({}) was announced",
                f.name(),
                crate::column::type_name(f.data_type()),
                e.name(),
                crate::column::type_name(e.data_type())
            )));
        }
    }
    Ok(())
}
