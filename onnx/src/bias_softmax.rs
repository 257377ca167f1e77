//! `Softmax(x + bias)` over the last axis, the bias added while each row is in cache.
//!
//! Why: every ParT attention block adds the pair-embedding bias (and the padding mask) to its
//! `[N, heads, P, P]` attention scores and takes the softmax over the keys. tract runs the
//! add and the softmax as two operators, each streaming the whole tensor through memory
//! (4 MB per event and block at P = 256). Here each row gets its bias and loses its maximum
//! while it is in cache, and a block of rows goes through tract's own exponential kernel (the
//! one of its `Softmax`), so the result is what tract computes on the sum up to the order of
//! the additions in each row's total. The class blocks' bias is a padding mask over the keys
//! alone, broadcast here over the heads.

use super::lanes::{lane_max, lane_sum};
use super::rewrite::rewrite_all;
use hh4b_simd::Kernel;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::math::Add;
use tract_onnx::tract_core::ops::nn::{Softmax, SoftmaxKind};
use tract_onnx::tract_core::tract_linalg::reduce::MapReduce;
use tract_onnx::tract_core::tract_linalg::routines::Func;

/// `softmax(x + bias)` over the last axis; `x` and `bias` are f32 tensors of one rank, `bias`
/// of `x`'s shape or broadcast to it along its axes of size 1.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct BiasSoftmax;

impl Op for BiasSoftmax {
    fn name(&self) -> StaticName {
        "BiasSoftmax".into()
    }

    op_as_typed_op!();
}

impl EvalOp for BiasSoftmax {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let (x, bias) = args_2!(inputs);
        if x.rank() == 0 {
            bail!("BiasSoftmax: scalar scores have no axis to normalise");
        }
        let bias = full_bias(&bias, x.shape())
            .map_err(|e| format_err!("BiasSoftmax: scores {:?}: {e}", x.shape()))?;
        let row = x.shape()[x.rank() - 1];
        let mut out = x.into_tensor();
        let bias = bias.try_as_plain_ram()?;
        let mut plain = out.try_as_plain_ram_mut()?;
        BiasedSoftmaxRows::new()?.run(
            plain.as_slice_mut::<f32>()?,
            bias.as_slice::<f32>()?,
            row,
        )?;
        drop(plain);
        Ok(tvec!(out.into_tvalue()))
    }
}

/// `bias` as a tensor of `shape`: itself, or broadcast along its axes of size 1.
pub fn full_bias<'a>(bias: &'a TValue, shape: &[usize]) -> TractResult<Cow<'a, Tensor>> {
    if bias.shape() == shape {
        return Ok(Cow::Borrowed(&**bias));
    }
    let broadcastable = !shape.is_empty()
        && bias.rank() == shape.len()
        && bias
            .shape()
            .iter()
            .zip(shape)
            .all(|(b, s)| b == s || *b == 1);
    if !broadcastable {
        bail!("bias {:?} does not broadcast to {shape:?}", bias.shape());
    }
    Ok(Cow::Owned(bias.broadcast_to_shape(shape)?))
}

/// Rows of scores with their bias, this many values at a time (64 KiB, in cache): each block
/// takes one call of tract's exponential kernel, however short its rows (SophonAK4's are 8 to
/// 128 long; a kernel call per row cost more than its arithmetic).
const BLOCK: usize = 16 * 1024;

/// Softmax of scores plus bias, row by row: the bias added and the row's maximum taken out
/// while the row is in cache, tract's exponential kernel over a block of rows, then each row
/// scaled by the inverse of its sum.
pub struct BiasedSoftmaxRows {
    exp_sum: Box<dyn MapReduce<f32, f32>>,
}

impl BiasedSoftmaxRows {
    /// The kernel tract picks for this machine.
    pub fn new() -> TractResult<Self> {
        Ok(BiasedSoftmaxRows {
            exp_sum: Func::Softmax2.map_reduce_f32()?,
        })
    }

    /// `scores` ← softmax(`scores` + `bias`) over each row of `row` values (both slices hold
    /// whole rows, one bias row per score row).
    pub fn run(&self, scores: &mut [f32], bias: &[f32], row: usize) -> TractResult<()> {
        if row == 0 {
            return Ok(());
        }
        if scores.len() != bias.len() || scores.len() % row != 0 {
            bail!(
                "softmax of {} scores with {} bias values in rows of {row}",
                scores.len(),
                bias.len()
            );
        }
        hh4b_simd::run(SoftmaxBlocks {
            exp_sum: &*self.exp_sum,
            scores,
            bias,
            row,
        })
    }
}

/// The work of [`BiasedSoftmaxRows::run`], as a [`Kernel`] compiled for the CPU's widest
/// vectors (the same bits on each; the exponential is tract's kernel for this CPU).
struct SoftmaxBlocks<'a> {
    exp_sum: &'a dyn MapReduce<f32, f32>,
    scores: &'a mut [f32],
    bias: &'a [f32],
    row: usize,
}

impl Kernel for SoftmaxBlocks<'_> {
    type Output = TractResult<()>;

    #[inline(always)]
    fn run(self) -> TractResult<()> {
        let row = self.row;
        let block = row * (BLOCK / row).max(1);
        for (scores, bias) in self.scores.chunks_mut(block).zip(self.bias.chunks(block)) {
            for (scores, bias) in scores.chunks_exact_mut(row).zip(bias.chunks_exact(row)) {
                scores.iter_mut().zip(bias).for_each(|(s, b)| *s += b);
                let max = lane_max(scores);
                scores.iter_mut().for_each(|s| *s -= max);
            }
            // exp(x - 0) in place; the block's total is of no use.
            self.exp_sum.run_with_params(scores, 0.0)?;
            for scores in scores.chunks_exact_mut(row) {
                let inverse = lane_sum(scores, |x| x).recip();
                scores.iter_mut().for_each(|s| *s *= inverse);
            }
        }
        Ok(())
    }
}

impl TypedOp for BiasSoftmax {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(f32::fact(inputs[0].shape.to_tvec())))
    }
}

/// Replaces every float softmax over the last axis of an `Add` of two f32 tensors, one of the
/// sum's shape and one that broadcasts to it (the `Add` read by the softmax alone), by
/// [`BiasSoftmax`]; returns how many it replaced.
pub fn fuse_bias_softmaxes(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(
        model,
        |model, id| Ok(fusable(model, id)?.then_some(())),
        |model, id, ()| {
            let softmax = model.node(id);
            let Some((x, bias)) = scores_and_bias(model, softmax.inputs[0].node)? else {
                bail!("fuse_bias_softmax: {} lost its scores", softmax.name);
            };
            let mut patch = TypedModelPatch::new("fuse_bias_softmax");
            let taps = patch.taps(model, &[x, bias])?;
            let name = format!("{}.bias_softmax", softmax.name);
            let out = patch.wire_node(name, BiasSoftmax, &taps)?;
            patch.shunt_outside(model, id.into(), out[0])?;
            Ok(patch)
        },
    )
}

/// Whether node `id` is a softmax [`fuse_bias_softmaxes`] can fuse with the `Add` before it.
fn fusable(model: &TypedModel, id: usize) -> TractResult<bool> {
    let node = model.node(id);
    let Some(softmax) = node.op_as::<Softmax>() else {
        return Ok(false);
    };
    let fact = model.outlet_fact(id.into())?;
    let last_axis = fact.rank() > 0 && *softmax.axes == [fact.rank() - 1];
    if !last_axis || softmax.kind != SoftmaxKind::Softmax || softmax.quant_output_dt.is_some() {
        return Ok(false);
    }
    let add = model.node(node.inputs[0].node);
    let single_reader = add.outputs.len() == 1 && add.outputs[0].successors.len() == 1;
    if !add.op_as::<TypedBinOp>().is_some_and(|op| op.0.is::<Add>()) || !single_reader {
        return Ok(false);
    }
    Ok(scores_and_bias(model, add.id)?.is_some())
}

/// The inputs of the `Add` at `id` as (scores, bias): the scores of the sum's own shape, the
/// bias of that shape or broadcast to it along axes of size 1 (a mask over the keys), all f32.
fn scores_and_bias(model: &TypedModel, id: usize) -> TractResult<Option<(OutletId, OutletId)>> {
    let add = model.node(id);
    let fact = model.outlet_fact(id.into())?;
    let f32_only = add
        .inputs
        .iter()
        .chain([&OutletId::from(id)])
        .map(|o| Ok(model.outlet_fact(*o)?.datum_type == f32::datum_type()))
        .collect::<TractResult<Vec<bool>>>()?;
    if add.inputs.len() != 2 || f32_only.contains(&false) {
        return Ok(None);
    }
    for (x, bias) in [(0, 1), (1, 0)] {
        let (x, bias) = (add.inputs[x], add.inputs[bias]);
        let (xf, bf) = (model.outlet_fact(x)?, model.outlet_fact(bias)?);
        let broadcasts = bf.rank() == xf.rank()
            && bf
                .shape
                .iter()
                .zip(xf.shape.iter())
                .all(|(b, x)| b == x || *b == 1.to_dim());
        if xf.shape == fact.shape && broadcasts {
            return Ok(Some((x, bias)));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};

    /// `BiasSoftmax` alone as a model over an `x` of `shape` and a bias of `bias_shape`.
    fn run_alone(
        x: &[f32],
        shape: &[usize],
        bias: &[f32],
        bias_shape: &[usize],
    ) -> TractResult<Vec<f32>> {
        let mut model = TypedModel::default();
        let a = model.add_source("x", f32::fact(shape))?;
        let b = model.add_source("bias", f32::fact(bias_shape))?;
        let out = model.wire_node("bias_softmax", BiasSoftmax, &[a, b])?;
        model.select_output_outlets(&out)?;
        let inputs = tvec![
            Tensor::from_shape(shape, x)?.into_tvalue(),
            Tensor::from_shape(bias_shape, bias)?.into_tvalue()
        ];
        let out = model.into_runnable()?.run(inputs)?;
        Ok(out[0]
            .to_plain_array_view::<f32>()?
            .iter()
            .copied()
            .collect())
    }

    /// Checks `got` (rows of 3) against exp / Σ exp of `x` plus the bias row `bias_row(r)`.
    fn check_rows(got: &[f32], x: &[f32], bias_row: impl Fn(usize) -> [f32; 3]) {
        for r in 0..got.len() / 3 {
            let z: Vec<f64> = (0..3)
                .map(|k| (x[3 * r + k] + bias_row(r)[k]) as f64)
                .collect();
            let sum: f64 = z.iter().map(|v| v.exp()).sum();
            for k in 0..3 {
                let want = z[k].exp() / sum;
                let diff = (got[3 * r + k] as f64 - want).abs();
                assert!(diff < 1e-6, "row {r}: {got:?}");
            }
        }
    }

    #[test]
    fn rows_get_the_same_bits_on_every_instruction_set() {
        let softmax = BiasedSoftmaxRows::new().unwrap();
        let bias = crate::test_models::values(17 * 6, 4);
        let rows = |isa| {
            let mut scores = crate::test_models::values(17 * 6, 3);
            let blocks = SoftmaxBlocks {
                exp_sum: &*softmax.exp_sum,
                scores: &mut scores,
                bias: &bias,
                row: 17,
            };
            hh4b_simd::run_on(isa, blocks).unwrap();
            scores
        };
        hh4b_simd::same_on_every_isa(rows);
    }

    #[test]
    fn rows_get_their_bias_then_a_softmax() {
        let x = values(6, 3);
        let bias = [0.0f32, 1.0, -1.0, 2.0, 0.0, 0.5];
        let got = run_alone(&x, &[2, 3], &bias, &[2, 3]).unwrap();
        check_rows(&got, &x, |r| {
            [bias[3 * r], bias[3 * r + 1], bias[3 * r + 2]]
        });
    }

    #[test]
    fn a_mask_over_the_keys_alone_is_broadcast_over_the_rows() {
        let x = values(6, 4);
        let mask = [0.0f32, f32::NEG_INFINITY, 0.0];
        let got = run_alone(&x, &[1, 2, 3], &mask, &[1, 1, 3]).unwrap();
        check_rows(&got, &x, |_| mask);
        assert!(got[1] == 0.0 && got[4] == 0.0, "masked keys get nothing");
        let err = run_alone(&x, &[1, 2, 3], &[0.0; 2], &[1, 1, 2]).unwrap_err();
        assert!(format!("{err:?}").contains("does not broadcast"), "{err:?}");
    }

    #[test]
    fn the_tiny_parts_attention_softmaxes_fuse_and_match_tract() {
        let plain = tiny_part();
        let mut fused = plain.clone();
        // The tiny model's two particle blocks (scores plus pair bias and mask) and its class
        // block (scores plus a mask over the keys, broadcast over the heads).
        assert_eq!(fuse_bias_softmaxes(&mut fused).unwrap(), 3);
        let inputs = tiny_part_inputs(2, 23);
        let worst = max_difference(&run(plain, &inputs), &run(fused, &inputs));
        assert!(worst < 1e-6, "worst difference {worst}");
    }
}
