//! The coordinates of a triangle of a matrix of one value, written out directly.
//!
//! Why: ParT's exporter finds the particle pairs of its pair embedding as
//! `NonZero(Trilu(ConstantOfShape([P, P], 1), k))`: a `P × P` matrix filled, its other
//! triangle zeroed element by element through ndarray's index iterator, then scanned for
//! non-zeros. Both depend only on `P`, but `P` is symbolic, so tract cannot fold them: 1.9 and
//! 2.7 ms of the paper-size ParT's 102 ms per event at P = 256 (BENCHMARKS.md). Here the
//! kept coordinates are counted and written in the order `NonZero` gives them (row-major).
//!
//! The pass replaces a `NonZero` that reads only a `Trilu` of a tensor tract knows to be
//! uniform and non-zero (the `ConstantOfShape`), with a constant `k`; anything else is left
//! alone. The output is the same tensor, index for index (a unit test against tract).

use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::array::Trilu;
use tract_onnx_opl::non_zero::NonZero;

/// `NonZero(Trilu(x, k))` for an `x` of one non-zero value: inputs `x` (only its shape is
/// read) and `k`; the output is `[rank, count]` i64, as `NonZero`'s.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TriangleIndices {
    /// Whether the upper triangle is kept (`Trilu`'s `upper`).
    pub upper: bool,
    /// The symbol of the count, `NonZero`'s (the facts after it use it).
    pub count: Symbol,
}

impl Op for TriangleIndices {
    fn name(&self) -> StaticName {
        "TriangleIndices".into()
    }

    fn mints_runtime_symbols(&self) -> bool {
        true
    }

    op_as_typed_op!();
}

impl TriangleIndices {
    /// Whether `Trilu` keeps element (`row`, `col`).
    fn keeps(&self, row: i64, col: i64, k: i64) -> bool {
        if self.upper {
            col >= row + k
        } else {
            col <= row + k
        }
    }
}

impl EvalOp for TriangleIndices {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let (x, k) = args_2!(inputs);
        let k = *k.try_as_plain_ram()?.to_scalar::<i64>()?;
        let shape = x.shape();
        let rank = shape.len();
        if rank < 2 {
            bail!("TriangleIndices: a tensor of rank {rank}, Trilu needs 2 or more");
        }
        let (rows, cols) = (shape[rank - 2], shape[rank - 1]);
        let matrices: usize = shape[..rank - 2].iter().product();
        let kept: Vec<(usize, usize)> = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (r, c)))
            .filter(|&(r, c)| self.keeps(r as i64, c as i64, k))
            .collect();
        let count = matrices * kept.len();
        let mut output = Tensor::zero::<i64>(&[rank, count])?;
        let mut plain = output.try_as_plain_ram_mut()?;
        let out = plain.as_slice_mut::<i64>()?;
        for m in 0..matrices {
            // The leading coordinates of matrix `m`, row-major.
            let mut lead = m;
            for axis in (0..rank - 2).rev() {
                let at = &mut out[axis * count + m * kept.len()..][..kept.len()];
                at.fill((lead % shape[axis]) as i64);
                lead /= shape[axis];
            }
            for (i, &(r, c)) in kept.iter().enumerate() {
                out[(rank - 2) * count + m * kept.len() + i] = r as i64;
                out[(rank - 1) * count + m * kept.len() + i] = c as i64;
            }
        }
        drop(plain);
        Ok(tvec!(output.into_tvalue()))
    }
}

impl TypedOp for TriangleIndices {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(i64::fact([
            inputs[0].rank().to_dim(),
            self.count.to_dim()
        ])))
    }
}

/// Replaces every `NonZero(Trilu(uniform non-zero x, constant k))` of `model` by
/// [`TriangleIndices`]; returns how many it replaced.
pub fn use_triangle_indices(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, triangle_of_one_value, |model, id, (op, trilu)| {
        let mut patch = TypedModelPatch::new("triangle_indices");
        let taps = patch.taps(model, &model.node(trilu).inputs)?;
        let name = format!("{}.triangle_indices", model.node(id).name);
        let out = patch.wire_node(name, op, &taps)?;
        patch.shunt_outside(model, id.into(), out[0])?;
        Ok(patch)
    })
}

/// If node `id` is a `NonZero` [`use_triangle_indices`] replaces: its replacement and the
/// `Trilu` it reads.
fn triangle_of_one_value(
    model: &TypedModel,
    id: usize,
) -> TractResult<Option<(TriangleIndices, usize)>> {
    let node = model.node(id);
    let Some(non_zero) = node.op_as::<NonZero>() else {
        return Ok(None);
    };
    let [input] = node.inputs[..] else {
        return Ok(None);
    };
    let trilu = model.node(input.node);
    let Some(op) = trilu.op_as::<Trilu>() else {
        return Ok(None);
    };
    let [x, k] = trilu.inputs[..] else {
        return Ok(None);
    };
    let (x, k) = (model.outlet_fact(x)?, model.outlet_fact(k)?);
    let one_value = x
        .uniform
        .as_ref()
        .map(|u| u.cast_to_scalar::<f64>().map(|v| v != 0.0))
        .transpose()?
        .unwrap_or(false);
    let constant_k = k
        .konst
        .as_ref()
        .is_some_and(|k| k.datum_type() == i64::datum_type() && k.len() == 1);
    let replaceable =
        one_value && constant_k && x.rank() >= 2 && trilu.outputs[0].successors.len() == 1;
    Ok(replaceable.then(|| {
        let replacement = TriangleIndices {
            upper: op.upper,
            count: non_zero.count.clone(),
        };
        (replacement, trilu.id)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{tiny_part, tiny_part_inputs};
    use tract_onnx::tract_core::ops::array::MultiBroadcastTo;

    /// `NonZero(Trilu(ones of shape, k))` as a model of a symbolic `P × P` (or `B × P × P`).
    fn triangle_model(upper: bool, k: i64, batch: Option<usize>) -> TypedModel {
        let mut model = TypedModel::default();
        let p = model.symbols.sym("P");
        let mut dims: TVec<TDim> = tvec![p.to_dim(), p.to_dim()];
        if let Some(b) = batch {
            dims.insert(0, b.to_dim());
        }
        // The source only gives P; the matrix is a broadcast constant, as tract makes it.
        model.add_source("x", f32::fact(&dims)).unwrap();
        let one = model.add_const("one", rctensor0(1f32)).unwrap();
        let ones = model
            .wire_node("ones", MultiBroadcastTo { shape: dims.into() }, &[one])
            .unwrap();
        let k = model.add_const("k", rctensor0(k)).unwrap();
        let kept = model
            .wire_node("trilu", Trilu { upper }, &[ones[0], k])
            .unwrap();
        let count = model.symbols.sym("count");
        let out = model
            .wire_node("non_zero", NonZero { count }, &kept)
            .unwrap();
        model.select_output_outlets(&out).unwrap();
        model
    }

    fn indices(model: TypedModel, p: usize, batch: Option<usize>) -> (Vec<usize>, Vec<i64>) {
        let shape: Vec<usize> = batch.into_iter().chain([p, p]).collect();
        let input = Tensor::zero::<f32>(&shape).unwrap().into_tvalue();
        let out = model.into_runnable().unwrap().run(tvec![input]).unwrap();
        let view = out[0].to_plain_array_view::<i64>().unwrap();
        (view.shape().to_vec(), view.iter().copied().collect())
    }

    #[test]
    fn triangles_are_the_coordinates_nonzero_finds() {
        for (upper, k, batch) in [
            (false, 0, None),
            (false, -1, None),
            (true, 1, None),
            (true, 0, Some(3)),
        ] {
            let plain = triangle_model(upper, k, batch);
            let mut replaced = plain.clone();
            assert_eq!(use_triangle_indices(&mut replaced).unwrap(), 1);
            for p in [0, 1, 5] {
                assert_eq!(
                    indices(replaced.clone(), p, batch),
                    indices(plain.clone(), p, batch),
                    "upper {upper}, k {k}, batch {batch:?}, P {p}"
                );
            }
        }
    }

    #[test]
    fn the_tiny_parts_pair_indices_are_replaced_and_match_tract() {
        let plain = tiny_part();
        let mut replaced = plain.clone();
        assert_eq!(use_triangle_indices(&mut replaced).unwrap(), 1);
        let inputs = tiny_part_inputs(3, 29);
        assert_eq!(
            crate::test_models::run(replaced, &inputs),
            crate::test_models::run(plain, &inputs)
        );
    }
}
