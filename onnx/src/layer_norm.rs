//! Layer normalisation over the last axis with sums kept in sixteen lanes ([`lane_sum`]).
//!
//! Why: tract's `LayerNorm` takes each row's variance through its fused RmsNorm kernel, which
//! has a vector body only for AVX-512; on other x86 machines (the AMD EPYC VM of
//! BENCHMARKS.md, AVX2) it falls back to a scalar loop whose every addition waits on the one
//! before. That made layer norms 5 % of the paper-size ParT and 10 % of SophonAK4. Here the
//! mean and the variance are summed in sixteen independent lanes, which the compiler turns
//! into vector adds on any x86-64 (and AVX2 ones where the CPU has it, [`hh4b_simd`]), in the
//! same two passes (mean, then squared deviations) as
//! tract, so the result differs from tract's only by the order of the additions.
//!
//! The pass replaces every f32 `LayerNorm` over the last axis (tract detects them from the
//! ONNX exporters' `ReduceMean → Sub → …` chains in decluttering) and folds in the constant
//! per-channel `Mul` and `Add` after it (the learned scale and shift, which tract would run as
//! two more passes over the tensor); other axes stay with tract. Parity with tract's own
//! evaluation is a unit test here.

use super::lanes::lane_sum;
use super::rewrite::rewrite_all;
use hh4b_simd::Kernel;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::math::{Add, Mul};
use tract_onnx::tract_core::ops::nn::LayerNorm;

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
            hh4b_simd::run(NormRows {
                data,
                dim,
                eps,
                affine,
            });
        }
        drop(plain);
        Ok(tvec!(x.into_tvalue()))
    }
}

/// The rows of one layer norm in place, as a [`Kernel`] compiled for the CPU's widest vectors
/// (the same bits on each).
struct NormRows<'a> {
    data: &'a mut [f32],
    dim: usize,
    eps: f32,
    affine: Option<(&'a [f32], &'a [f32])>,
}

impl Kernel for NormRows<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        for row in self.data.chunks_exact_mut(self.dim) {
            normalize(row, self.eps);
            if let Some((scale, bias)) = self.affine {
                row.iter_mut()
                    .zip(scale.iter().zip(bias))
                    .for_each(|(v, (s, b))| *v = *v * s + b);
            }
        }
    }
}

/// One row in place: `(x - mean) / sqrt(var + eps)`.
#[inline(always)]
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

/// Replaces every f32 `LayerNorm` over the last axis of `model` by [`LastAxisLayerNorm`],
/// with the per-channel constant `Mul` and `Add` that follow it (the learned affine part, as
/// ONNX exporters write it) folded in; returns how many it replaced.
pub fn use_last_axis_layer_norms(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, last_axis_layer_norm, |model, id, (op, affine)| {
        let node = model.node(id);
        let mut patch = TypedModelPatch::new("last_axis_layer_norm");
        let mut taps = patch.taps(model, &node.inputs)?;
        let mut last = id;
        if let Some(affine) = affine {
            for (name, values) in [("scale", affine.scale), ("bias", affine.bias)] {
                let konst = patch.add_const(format!("{}.{name}", node.name), tensor1(&values))?;
                taps.push(konst);
            }
            last = affine.last;
        }
        let out = patch.wire_node(format!("{}.last_axis", node.name), op, &taps)?;
        patch.shunt_outside(model, last.into(), out[0])?;
        Ok(patch)
    })
}

/// The affine part after a layer norm: `· scale + bias`, and the node that ends it.
struct Affine {
    scale: Vec<f32>,
    bias: Vec<f32>,
    last: usize,
}

/// The node read alone by node `id`, with the values of its constant other input if it is
/// a `Mul` (`is_mul`) or `Add` of `id` and a constant of `dim` values along the last axis.
fn per_channel(
    model: &TypedModel,
    id: usize,
    dim: usize,
    is_mul: bool,
) -> TractResult<Option<(usize, Vec<f32>)>> {
    let successors = &model.node(id).outputs[0].successors;
    let [next] = successors[..] else {
        return Ok(None);
    };
    let node = model.node(next.node);
    let Some(op) = node.op_as::<TypedBinOp>() else {
        return Ok(None);
    };
    if (is_mul && !op.0.is::<Mul>()) || (!is_mul && !op.0.is::<Add>()) || node.inputs.len() != 2 {
        return Ok(None);
    }
    let other = node.inputs[1 - next.slot];
    let shape_kept =
        model.outlet_fact(next.node.into())?.shape == model.outlet_fact(id.into())?.shape;
    let values = model.outlet_fact(other)?.konst.as_ref().filter(|k| {
        k.datum_type() == f32::datum_type() && k.len() == dim && k.shape().last() == Some(&dim)
    });
    match values {
        Some(k) if shape_kept => Ok(Some((
            next.node,
            k.try_as_plain_ram()?.as_slice::<f32>()?.to_vec(),
        ))),
        _ => Ok(None),
    }
}

/// If node `id` is a `LayerNorm` [`use_last_axis_layer_norms`] replaces, its replacement and
/// the affine part to fold into it.
fn last_axis_layer_norm(
    model: &TypedModel,
    id: usize,
) -> TractResult<Option<(LastAxisLayerNorm, Option<Affine>)>> {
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
    let shape = &model.outlet_fact(node.inputs[0])?.shape;
    let rank = shape.rank();
    if !f32_only || rank == 0 || op.axis != rank - 1 || op.eps.rank() != 0 {
        return Ok(None);
    }
    let replacement = LastAxisLayerNorm {
        eps: op.eps.clone(),
    };
    // The affine part folds only into a norm without one, over a dimension known here.
    let dim = shape[rank - 1]
        .to_usize()
        .ok()
        .filter(|_| node.inputs.len() == 1);
    let Some(dim) = dim else {
        return Ok(Some((replacement, None)));
    };
    let affine = match per_channel(model, id, dim, true)? {
        Some((mul, scale)) => match per_channel(model, mul, dim, false)? {
            Some((last, bias)) => Some(Affine { scale, bias, last }),
            None => Some(Affine {
                scale,
                bias: vec![0.0; dim],
                last: mul,
            }),
        },
        None => None,
    };
    Ok(Some((replacement, affine)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};
    use tract_onnx::tract_core::ops::math::{add, mul};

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
    fn rows_get_the_same_bits_on_every_instruction_set() {
        let (scale, bias) = (values(37, 12), values(37, 13));
        let normed = |isa| {
            let mut data = values(37 * 5, 11);
            let rows = NormRows {
                data: &mut data,
                dim: 37,
                eps: 1e-5,
                affine: Some((&scale, &bias)),
            };
            hh4b_simd::run_on(isa, rows);
            data
        };
        hh4b_simd::same_on_every_isa(normed);
    }

    #[test]
    fn the_scale_and_shift_after_a_norm_fold_into_it_and_match_tract() {
        // x [3, 5] → LayerNorm → · scale[5] → + shift[5] → · 2 (a scalar, not folded).
        let mut model = TypedModel::default();
        let x = model.add_source("x", f32::fact([3, 5])).unwrap();
        let norm = LayerNorm {
            axis: 1,
            eps: rctensor0(1e-5f32),
        };
        let mut wire = model.wire_node("norm", norm, &[x]).unwrap()[0];
        let per_channel = |seed| Tensor::from_shape(&[1, 5], &values(5, seed)).unwrap();
        let constants = [
            (per_channel(8), mul()),
            (per_channel(9), add()),
            (tensor2(&[[2.0f32]]), mul()),
        ];
        for (k, (value, op)) in constants.into_iter().enumerate() {
            let c = model.add_const(format!("c{k}"), value).unwrap();
            wire = model.wire_node(format!("op{k}"), op, &[wire, c]).unwrap()[0];
        }
        model.select_output_outlets(&[wire]).unwrap();
        let mut replaced = model.clone();
        assert_eq!(use_last_axis_layer_norms(&mut replaced).unwrap(), 1);
        let binary_ops = replaced
            .nodes()
            .iter()
            .filter(|n| n.op_is::<TypedBinOp>())
            .count();
        assert_eq!(binary_ops, 1, "only the scalar product is left");
        let input = tvec![
            Tensor::from_shape(&[3, 5], &values(15, 10))
                .unwrap()
                .into_tvalue()
        ];
        let worst = max_difference(&run(model, &input), &run(replaced, &input));
        assert!(worst < 1e-5, "worst difference {worst}");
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
