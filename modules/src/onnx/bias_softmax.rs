//! `Softmax(x + bias)` over the last axis, the bias added while each row is in cache.
//!
//! Why: every ParT attention block adds the pair-embedding bias (and the padding mask) to its
//! `[N, heads, P, P]` attention scores and takes the softmax over the keys. tract runs the
//! add and the softmax as two operators, each streaming the whole tensor through memory
//! (4 MB per event and block at P = 256). Here each row gets its bias and loses its maximum
//! while it is in cache, and a block of rows goes through tract's own exponential kernel (the
//! one of its `Softmax`), so the result is what tract computes on the sum up to the order of
//! the additions in each row's total.

use super::lanes::{lane_max, lane_sum};
use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::math::Add;
use tract_onnx::tract_core::ops::nn::{Softmax, SoftmaxKind};
use tract_onnx::tract_core::tract_linalg::reduce::MapReduce;
use tract_onnx::tract_core::tract_linalg::routines::Func;

/// `softmax(x + bias)` over the last axis; `x` and `bias` are f32 tensors of one shape.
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
        if x.shape() != bias.shape() || x.rank() == 0 {
            bail!(
                "BiasSoftmax: scores {:?} and bias {:?}",
                x.shape(),
                bias.shape()
            );
        }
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
        let block = row * (BLOCK / row).max(1);
        for (scores, bias) in scores.chunks_mut(block).zip(bias.chunks(block)) {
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

/// Replaces every float softmax over the last axis of an `Add` of two f32 tensors of one
/// shape (read by the softmax alone) by [`BiasSoftmax`]; returns how many it replaced.
pub fn fuse_bias_softmaxes(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(
        model,
        |model, id| Ok(fusable(model, id)?.then_some(())),
        |model, id, ()| {
            let softmax = model.node(id);
            let add = model.node(softmax.inputs[0].node);
            let mut patch = TypedModelPatch::new("fuse_bias_softmax");
            let taps = patch.taps(model, &add.inputs)?;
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
    let (a, b) = (
        model.outlet_fact(add.inputs[0])?,
        model.outlet_fact(add.inputs[1])?,
    );
    let f32_only = [a, b, fact]
        .iter()
        .all(|f| f.datum_type == f32::datum_type());
    Ok(f32_only && a.shape == b.shape && a.shape == fact.shape)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::onnx::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};

    /// `BiasSoftmax` alone as a model over `shape`d inputs.
    fn run_alone(x: &[f32], bias: &[f32], shape: &[usize]) -> TractResult<Vec<f32>> {
        let mut model = TypedModel::default();
        let a = model.add_source("x", f32::fact(shape))?;
        let b = model.add_source("bias", f32::fact(shape))?;
        let out = model.wire_node("bias_softmax", BiasSoftmax, &[a, b])?;
        model.select_output_outlets(&out)?;
        let inputs = [x, bias].map(|v| Tensor::from_shape(shape, v).unwrap().into_tvalue());
        let out = model.into_runnable()?.run(inputs.into_iter().collect())?;
        Ok(out[0]
            .to_plain_array_view::<f32>()?
            .iter()
            .copied()
            .collect())
    }

    #[test]
    fn rows_get_their_bias_then_a_softmax() {
        let x = values(6, 3);
        let bias = [0.0f32, 1.0, -1.0, 2.0, 0.0, 0.5];
        let got = run_alone(&x, &bias, &[2, 3]).unwrap();
        for r in 0..2 {
            let z: Vec<f64> = (0..3)
                .map(|k| (x[3 * r + k] + bias[3 * r + k]) as f64)
                .collect();
            let sum: f64 = z.iter().map(|v| v.exp()).sum();
            for k in 0..3 {
                let want = z[k].exp() / sum;
                assert!(
                    (got[3 * r + k] as f64 - want).abs() < 1e-6,
                    "row {r}: {got:?}"
                );
            }
        }
    }

    #[test]
    fn the_tiny_parts_attention_softmaxes_fuse_and_match_tract() {
        let plain = tiny_part();
        let mut fused = plain.clone();
        // The tiny model's two particle blocks; its class block's mask has another shape
        // than its scores (broadcast), which stays with tract.
        assert_eq!(fuse_bias_softmaxes(&mut fused).unwrap(), 2);
        let inputs = tiny_part_inputs(2, 23);
        let worst = max_difference(&run(plain, &inputs), &run(fused, &inputs));
        assert!(worst < 1e-6, "worst difference {worst}");
    }
}
