//! Made-up model inputs of plausible values, for what needs a model run before any event:
//! the model modules' check of a model's outputs at build time, and the benchmarks.

use super::model::OnnxModel;
use super::runner::SequenceItem;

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
