//! `hh4b merge`: the shards of a job made into what the unsharded job would have made.
//!
//! Outputs append each shard's files in shard order; analyzers merge each shard's parts'
//! accumulators in part order, as the unsharded job merges them, and then write their results
//! once; counters are summed and timing histograms merged.

use super::collect::Collector;
use super::state::ShardState;
use super::{RunSummary, available_cores, commit_outputs, write_reports};
use crate::error::FrameworkError;
use crate::job::Job;
use crate::schedule::EndKind;
use std::path::PathBuf;

/// One finished shard: its directory and what it saved.
pub struct ShardInput {
    /// The shard's output directory.
    pub dir: PathBuf,
    /// Its saved state ([`crate::executor::RunOptions::shard`]).
    pub state: ShardState,
}

/// Merges `shards` (in shard order) into the job's output directory. The wall time of the
/// merged report is the shards' summed wall time.
pub fn merge(job: Job, shards: &[ShardInput]) -> Result<RunSummary, FrameworkError> {
    let Job {
        schedule,
        mut outputs,
        out_dir,
        ..
    } = job;
    let threads = match schedule.process.threads {
        0 => available_cores(),
        n => n,
    };
    let mut collector = Collector::from_states(&schedule, shards.iter().map(|s| &s.state))?;
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| FrameworkError::Io(format!("cannot create {}: {e}", out_dir.display())))?;
    let appended = append_outputs(&schedule, &mut outputs, shards);
    if let Err(e) = appended {
        outputs.iter_mut().for_each(|o| o.abort());
        return Err(e);
    }
    let written = commit_outputs(&schedule, &mut outputs)?;
    let mut files: Vec<PathBuf> = written.into_iter().flatten().collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| FrameworkError::Io(format!("cannot start {threads} threads: {e}")))?;
    files.extend(pool.install(|| collector.finish_analyzers(&schedule))?);
    let wall: f64 = shards.iter().map(|s| s.state.wall_seconds).sum();
    let (trig, time) = collector.reports(&schedule, wall, threads);
    let mut summary = RunSummary {
        trig,
        time,
        files,
        shard_state: None,
    };
    write_reports(&out_dir, &mut summary)?;
    Ok(summary)
}

/// Opens every output and appends the shards' files to it, shard by shard.
fn append_outputs(
    schedule: &crate::schedule::Schedule,
    outputs: &mut [Box<dyn crate::module::Output>],
    shards: &[ShardInput],
) -> Result<(), FrameworkError> {
    for (i, m) in schedule.end_modules.iter().enumerate() {
        let EndKind::Output(o, schema) = &m.kind else {
            continue;
        };
        let fail = |e| FrameworkError::Module {
            label: m.label.clone(),
            type_name: m.type_name.clone(),
            event: None,
            error: e,
        };
        outputs[*o].open(schema.clone()).map_err(fail)?;
        for shard in shards {
            let files = shard.state.outputs.get(i).map_or(&[][..], Vec::as_slice);
            for relative in files {
                outputs[*o]
                    .append_shard_file(&shard.dir.join(relative), relative)
                    .map_err(fail)?;
            }
        }
    }
    Ok(())
}
