//! Runs a model on many variable-length items (jets, events): groups items of similar length
//! into batches, pads each batch only to its own longest item, and runs batches in parallel.
//!
//! Why: ParT's cost grows with the square of the particle count, so feeding each item at
//! its real length instead of the model's maximum saves most of the time, and sorting by
//! length keeps the padding inside a batch small. The batches depend only on the items and
//! the batch size, never on the thread count; and the zero padding changes no bit of an item's
//! scores (the kernels' sums take padded keys as exact zeros, `lanes.rs`), so an item gives the
//! same scores alone or in any batch (`tests/batch_invariance.rs`).

use super::model::{OnnxError, OnnxModel};
use rayon::prelude::*;

/// One item's inputs: `inputs[k]` is model input `k` as `[C_k, len]` row-major (channel
/// major, as the model's `[N, C, P]` layout without the batch axis).
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceItem {
    /// Number of particles (at least 1).
    pub len: usize,
    /// One buffer per model input.
    pub inputs: Vec<Vec<f32>>,
}

/// How items are grouped into batches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Batching {
    /// At most this many items per model call.
    pub max_batch: usize,
}

impl Default for Batching {
    fn default() -> Self {
        Batching { max_batch: 16 }
    }
}

/// The batches for items of lengths `lens`: item indices sorted by length (ties by index),
/// cut into runs of at most `max_batch`. Deterministic, independent of the thread count.
pub fn plan_batches(lens: &[usize], batching: Batching) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..lens.len()).collect();
    order.sort_by_key(|&i| (lens[i], i));
    order
        .chunks(batching.max_batch.max(1))
        .map(<[usize]>::to_vec)
        .collect()
}

/// Runs `model` on every item and returns its first output per item, in item order.
///
/// Batches run in parallel on the current rayon pool. Padding is zero (the mask input, like
/// every other input, is zero past an item's length).
pub fn run_items(
    model: &OnnxModel,
    items: &[SequenceItem],
    batching: Batching,
) -> Result<Vec<Vec<f32>>, OnnxError> {
    let channels: Vec<usize> = model.inputs().iter().map(|i| i.channels).collect();
    for (i, item) in items.iter().enumerate() {
        check_item(model, i, item, &channels)?;
    }
    let lens: Vec<usize> = items.iter().map(|i| i.len).collect();
    let batches = plan_batches(&lens, batching);
    let results: Vec<Vec<Vec<f32>>> = batches
        .par_iter()
        .map(|batch| run_batch(model, items, batch, &channels))
        .collect::<Result<_, _>>()?;
    let mut out: Vec<Vec<f32>> = vec![Vec::new(); items.len()];
    for (batch, rows) in batches.iter().zip(results) {
        for (&i, row) in batch.iter().zip(rows) {
            out[i] = row;
        }
    }
    Ok(out)
}

/// Runs the batches of [`run_items`] one after the other with tract's per-node timing and
/// returns the seconds per operator type over all of them, the most expensive first.
pub fn profile_items(
    model: &OnnxModel,
    items: &[SequenceItem],
    batching: Batching,
) -> Result<Vec<(String, f64)>, OnnxError> {
    let channels: Vec<usize> = model.inputs().iter().map(|i| i.channels).collect();
    for (i, item) in items.iter().enumerate() {
        check_item(model, i, item, &channels)?;
    }
    let lens: Vec<usize> = items.iter().map(|i| i.len).collect();
    let mut total: Vec<(String, f64)> = Vec::new();
    for batch in plan_batches(&lens, batching) {
        let (n, p, data) = pack_batch(items, &batch, &channels);
        for (op, secs) in model.profile(n, p, data)? {
            match total.iter_mut().find(|(o, _)| *o == op) {
                Some(entry) => entry.1 += secs,
                None => total.push((op, secs)),
            }
        }
    }
    total.sort_by(|a, b| b.1.total_cmp(&a.1));
    Ok(total)
}

fn check_item(
    model: &OnnxModel,
    index: usize,
    item: &SequenceItem,
    channels: &[usize],
) -> Result<(), OnnxError> {
    let fail = |message: String| OnnxError {
        path: model.path().to_path_buf(),
        message: format!("item {index}: {message}"),
    };
    if item.len == 0 {
        return Err(fail("has no particles".into()));
    }
    if item.inputs.len() != channels.len() {
        return Err(fail(format!(
            "{} inputs, the model has {}",
            item.inputs.len(),
            channels.len()
        )));
    }
    for ((buf, c), spec) in item.inputs.iter().zip(channels).zip(model.inputs()) {
        if buf.len() != c * item.len {
            return Err(fail(format!(
                "input '{}' holds {} values, expected {c} x {}",
                spec.name,
                buf.len(),
                item.len
            )));
        }
    }
    Ok(())
}

/// One model call on the items `batch`, padded to the longest of them.
fn run_batch(
    model: &OnnxModel,
    items: &[SequenceItem],
    batch: &[usize],
    channels: &[usize],
) -> Result<Vec<Vec<f32>>, OnnxError> {
    let (n, p, data) = pack_batch(items, batch, channels);
    model.run(n, p, data)
}

/// The inputs of one batch, `(n, p, data)` as [`OnnxModel::run`] takes them: the items
/// `batch` (checked by [`check_item`]) zero-padded to the longest of them.
fn pack_batch(
    items: &[SequenceItem],
    batch: &[usize],
    channels: &[usize],
) -> (usize, usize, Vec<Vec<f32>>) {
    let p = batch.iter().map(|&i| items[i].len).max().unwrap_or(1);
    let n = batch.len();
    let mut data: Vec<Vec<f32>> = channels.iter().map(|c| vec![0.0; n * c * p]).collect();
    for (slot, &i) in batch.iter().enumerate() {
        let item = &items[i];
        for ((dst, src), &c) in data.iter_mut().zip(&item.inputs).zip(channels) {
            for ch in 0..c {
                let to = (slot * c + ch) * p;
                dst[to..to + item.len].copy_from_slice(&src[ch * item.len..(ch + 1) * item.len]);
            }
        }
    }
    (n, p, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_group_similar_lengths_in_a_fixed_order() {
        let lens = [5, 1, 9, 1, 5, 3];
        let b = plan_batches(&lens, Batching { max_batch: 4 });
        assert_eq!(b, vec![vec![1, 3, 5, 0], vec![4, 2]]);
        let one = plan_batches(&lens, Batching { max_batch: 0 });
        assert_eq!(one.len(), 6, "a batch size of 0 is read as 1");
        assert!(plan_batches(&[], Batching::default()).is_empty());
    }
}
