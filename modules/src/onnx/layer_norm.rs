//! Layer normalisation over the last axis with sums kept in sixteen lanes.
//!
//! Why: tract's `LayerNorm` takes each row's variance through its fused RmsNorm kernel, which
//! has a vector body only for AVX-512; on other x86 machines (the AMD EPYC VM of
//! BENCHMARKS.md, AVX2) it falls back to a scalar loop whose every addition waits on the one
//! before. That made layer norms 5 % of the paper-size ParT and 10 % of SophonAK4. Here the
//! mean and the variance are summed in sixteen independent lanes, which the compiler turns
//! into vector adds on any x86-64, in the same two passes (mean, then squared deviations) as
//! tract, so the result differs from tract's only by the order of the additions.
//!
//! The pass replaces every f32 `LayerNorm` over the last axis (tract detects them from the
//! ONNX exporters' `ReduceMean → Sub → …` chains in decluttering); other axes stay with
//! tract. Parity with tract's own evaluation is a unit test here.

use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::nn::LayerNorm;

/// Independent partial sums per row: enough to fill two AVX or four SSE registers.
const LANES: usize = 16;

/// `(x - mean) / sqrt(var + eps)` over the last axis, then `· scale + bias` where the node
/// has those inputs (tract's `LayerNorm` contract: `[x]` or `[x, scale, bias]`, f32).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LastAxisLayerNorm {
    /// Added to the variance under the root.
    pub eps: Arc<Tensor>,
}

impl Op for LastAxisLayerNorm {
    fn name(&self) -> StaticName {
        "LastAxisLayerNorm".into()
    }

    op_as_typed_op!();
}

impl EvalOp for LastAxisLayerNorm {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let eps = self.eps.cast_to_scalar::<f32>()?;
        let mut inputs = inputs.into_iter();
        let Some(x) = inputs.next() else {
            bail!("LastAxisLayerNorm without an input");
        };
        let affine: TVec<TValue> = inputs.collect();
        let dim = x.shape().last().copied().unwrap_or(0);
        let mut x = x.into_tensor();
        let mut plain = x.try_as_plain_ram_mut()?;
        let data = plain.as_slice_mut::<f32>()?;
        let affine = match &affine[..] {
            [] => None,
            [scale, bias] => Some((scale.try_as_plain_ram()?, bias.try_as_plain_ram()?)),
            other => bail!(
                "LastAxisLayerNorm: {} inputs, expected 1 or 3",
                other.len() + 1
            ),
        };
        let affine = match &affine {
            Some((scale, bias)) => Some((scale.as_slice::<f32>()?, bias.as_slice::<f32>()?)),
            None => None,
        };
        if let Some((scale, bias)) = affine {
            if scale.len() != dim || bias.len() != dim {
                bail!(
                    "LastAxisLayerNorm: scale of {} and bias of {} for rows of {dim}",
                    scale.len(),
                    bias.len()
                );
            }
        }
        if dim > 0 {
            for row in data.chunks_exact_mut(dim) {
                normalize(row, eps);
                if let Some((scale, bias)) = affine {
                    row.iter_mut()
                        .zip(scale.iter().zip(bias))
                        .for_each(|(v, (s, b))| *v = *v * s + b);
                }
            }
        }
        drop(plain);
        Ok(tvec!(x.into_tvalue()))
    }
}

/// The sum of `f` over `row`, accumulated in [`LANES`] lanes.
fn lane_sum(row: &[f32], f: impl Fn(f32) -> f32) -> f32 {
    let (chunks, tail) = row.as_chunks::<LANES>();
    let mut lanes = [0f32; LANES];
    for chunk in chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane += f(x);
        }
    }
    lanes.iter().sum::<f32>() + tail.iter().map(|&x| f(x)).sum::<f32>()
}

/// One row in place: `(x - mean) / sqrt(var + eps)`.
fn normalize(row: &mut [f32], eps: f32) {
    let n = row.len() as f32;
    let mean = lane_sum(row, |x| x) / n;
    let variance = lane_sum(row, |x| (x - mean) * (x - mean)) / n;
    let inverse = (variance + eps).sqrt().recip();
    row.iter_mut().for_each(|x| *x = (*x - mean) * inverse);
}

impl TypedOp for LastAxisLayerNorm {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(f32::fact(inputs[0].shape.to_tvec())))
    }
}

/// Replaces every f32 `LayerNorm` over the last axis of `model` by [`LastAxisLayerNorm`];
/// returns how many it replaced.
pub fn use_last_axis_layer_norms(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, last_axis_layer_norm, |model, id, op| {
        let node = model.node(id);
        let mut patch = TypedModelPatch::new("last_axis_layer_norm");
        let taps = patch.taps(model, &node.inputs)?;
        let out = patch.wire_node(format!("{}.last_axis", node.name), op, &taps)?;
        patch.shunt_outside(model, id.into(), out[0])?;
        Ok(patch)
    })
}

/// If node `id` is a `LayerNorm` [`use_last_axis_layer_norms`] replaces, its replacement.
fn last_axis_layer_norm(model: &TypedModel, id: usize) -> TractResult<Option<LastAxisLayerNorm>> {
    let node = model.node(id);
    let Some(op) = node.op_as::<LayerNorm>() else {
        return Ok(None);
    };
    let mut facts = node
        .inputs
        .iter()
        .map(|i| model.outlet_fact(*i))
        .collect::<TractResult<Vec<_>>>()?;
    facts.push(model.outlet_fact(id.into())?);
    let f32_only = facts.iter().all(|f| f.datum_type == f32::datum_type());
    let rank = model.outlet_fact(node.inputs[0])?.rank();
    if !f32_only || rank == 0 || op.axis != rank - 1 || op.eps.rank() != 0 {
        return Ok(None);
    }
    Ok(Some(LastAxisLayerNorm {
        eps: op.eps.clone(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::onnx::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};

    #[test]
    fn a_row_is_centred_and_scaled_then_gets_its_affine_part() {
        // 19 values: a full chunk of sixteen lanes and a tail.
        let x = values(19, 5);
        let (scale, bias) = (values(19, 6), values(19, 7));
        let eps = 1e-5f32;
        let mut model = TypedModel::default();
        let wires = [
            model.add_source("x", f32::fact([1, 19])).unwrap(),
            model.add_const("scale", rctensor1(&scale)).unwrap(),
            model.add_const("bias", rctensor1(&bias)).unwrap(),
        ];
        let op = LastAxisLayerNorm {
            eps: rctensor0(eps),
        };
        let out = model.wire_node("norm", op, &wires).unwrap();
        model.select_output_outlets(&out).unwrap();
        let input = Tensor::from_shape(&[1, 19], &x).unwrap().into_tvalue();
        let got = run(model, &tvec![input]);
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / 19.0;
        let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / 19.0;
        for k in 0..19 {
            let want =
                (x[k] as f64 - mean) / (var + eps as f64).sqrt() * scale[k] as f64 + bias[k] as f64;
            assert!(
                (got[k] as f64 - want).abs() < 1e-5,
                "{k}: {} vs {want}",
                got[k]
            );
        }
    }

    #[test]
    fn the_tiny_parts_layer_norms_are_replaced_and_match_tract() {
        let plain = tiny_part();
        let mut replaced = plain.clone();
        let count = use_last_axis_layer_norms(&mut replaced).unwrap();
        assert!(count >= 10, "{count} layer norms replaced");
        assert!(!replaced.nodes().iter().any(|n| n.op_is::<LayerNorm>()));
        let inputs = tiny_part_inputs(3, 29);
        let worst = max_difference(&run(plain, &inputs), &run(replaced, &inputs));
        assert!(worst < 1e-5, "worst difference {worst}");
    }
}
