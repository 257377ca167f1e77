//! Timing a model on synthetic inputs through the loader and runner every module uses
//! (`hh4b model-bench`).
//!
//! Each iteration runs `batch × threads` items of `n_pf` particles through [`run_items`] on a
//! pool of `threads` rayon threads, i.e. one batch of `batch` items per thread; the figure is
//! the wall time per item (the inverse of the throughput).

use super::model::{NodeTime, OnnxError, OnnxModel};
use super::runner::{Batching, profile_items, run_items};
use super::synthetic::synthetic_items;
use std::time::Instant;

/// What to time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchSpec {
    /// Particles per item.
    pub n_pf: usize,
    /// Items per model call.
    pub batch: usize,
    /// Rayon threads (one batch each per iteration).
    pub threads: usize,
    /// Timed iterations (one untimed warm-up iteration runs first).
    pub iters: usize,
}

/// The result of [`bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Wall milliseconds per item over the timed iterations.
    pub ms_per_item: f64,
    /// Items timed.
    pub items: usize,
    /// Wall seconds of the timed iterations.
    pub seconds: f64,
}

fn pool(threads: usize, model: &OnnxModel) -> Result<rayon::ThreadPool, OnnxError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| OnnxError {
            path: model.path().to_path_buf(),
            message: format!("cannot start {threads} threads: {e}"),
        })
}

/// Times `model` as [`BenchSpec`] says.
pub fn bench(model: &OnnxModel, spec: BenchSpec) -> Result<BenchResult, OnnxError> {
    let items = synthetic_items(
        model,
        spec.batch.max(1) * spec.threads.max(1),
        spec.n_pf.max(1),
    );
    let batching = Batching {
        max_batch: spec.batch.max(1),
    };
    pool(spec.threads, model)?.install(|| {
        run_items(model, &items, batching)?;
        let start = Instant::now();
        for _ in 0..spec.iters.max(1) {
            run_items(model, &items, batching)?;
        }
        let seconds = start.elapsed().as_secs_f64();
        let timed = items.len() * spec.iters.max(1);
        Ok(BenchResult {
            ms_per_item: 1e3 * seconds / timed as f64,
            items: timed,
            seconds,
        })
    })
}

/// Seconds per operator type for one batch of the spec's shape, the most expensive first.
pub fn profile(model: &OnnxModel, spec: BenchSpec) -> Result<Vec<(String, f64)>, OnnxError> {
    let items = synthetic_items(model, spec.batch.max(1), spec.n_pf.max(1));
    profile_items(
        model,
        &items,
        Batching {
            max_batch: spec.batch.max(1),
        },
    )
}

/// The time of every node for one batch of the spec's shape, the most expensive first.
pub fn profile_nodes(model: &OnnxModel, spec: BenchSpec) -> Result<Vec<NodeTime>, OnnxError> {
    let (n, p) = (spec.batch.max(1), spec.n_pf.max(1));
    let items = synthetic_items(model, n, p);
    // Items of equal length: the batch `[n, C, p]` is their buffers one after the other.
    let data = (0..model.inputs().len())
        .map(|k| {
            items
                .iter()
                .flat_map(|i| i.inputs[k].iter().copied())
                .collect()
        })
        .collect();
    model.profile_nodes(n, p, data)
}
