//! Timing a model on synthetic inputs through the loader and runner every module uses
//! (`hh4b model-bench`).
//!
//! Each iteration runs `batch × threads` items of `n_pf` particles through [`run_items`] on a
//! pool of `threads` rayon threads, i.e. one batch of `batch` items per thread; the figure is
//! the wall time per item (the inverse of the throughput).

use super::model::{NodeTime, OnnxError, OnnxModel};
use super::runner::{Batching, SequenceItem, profile_items, run_items};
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

/// `n` items of `n_pf` particles with plausible, reproducible values: inputs whose name
/// contains `mask` are 1, 4-channel `vectors` inputs are (px, py, pz, E ≥ |p|), the rest are
/// spread over [−2, 2].
pub fn synthetic_items(model: &OnnxModel, n: usize, n_pf: usize) -> Vec<SequenceItem> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = move || {
        // xorshift64*: reproducible without a dependency.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| {
            let inputs = model
                .inputs()
                .iter()
                .map(|spec| {
                    let mut v: Vec<f32> = (0..spec.channels * n_pf)
                        .map(|_| 4.0 * uniform() - 2.0)
                        .collect();
                    if spec.name.contains("mask") {
                        v.fill(1.0);
                    } else if spec.name.contains("vectors") && spec.channels == 4 {
                        for k in 0..n_pf {
                            let p2: f32 = (0..3).map(|c| v[c * n_pf + k].powi(2)).sum();
                            v[3 * n_pf + k] = p2.sqrt() + 0.1;
                        }
                    }
                    v
                })
                .collect();
            SequenceItem { len: n_pf, inputs }
        })
        .collect()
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
