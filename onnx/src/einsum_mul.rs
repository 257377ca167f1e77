//! Einsums that sum over nothing, run as a broadcast product.
//!
//! Why: SophonAK4 scales each attention head by a learned factor with
//! `einsum('bthd,h->btdh', x, c_attn)` (ParT's `scale_heads`). No axis is summed, so it is
//! an element-wise product and a transpose, but tract's code generation lowers every
//! two-input `EinSum` to a matrix product, here with an inner dimension of one: 0.55 ms of
//! SophonAK4's 24 ms per batch of 16 jets at 32 particles, for each of its ten blocks, on
//! 32 768 multiplications (BENCHMARKS.md). tract has the same rewrite, but fires it only for
//! the einsums its own `ConvTranspose` lowering makes.
//!
//! The pass rewrites every two-input float `EinSum` in which each axis appears once in the
//! output and at most once in each input: each input is given unit axes for the output axes
//! it lacks and moved into the output's axis order, then the two are multiplied with
//! broadcasting. The products are the same, one multiplication per element, so the result
//! is bit-identical to tract's (a unit test).

use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::axes::Axis;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::array::MultiBroadcastTo;
use tract_onnx::tract_core::ops::einsum::EinSum;
use tract_onnx::tract_core::ops::math::mul;

/// Replaces every `EinSum` of `model` that sums over no axis by axis moves and a broadcast
/// `Mul`; returns how many it replaced.
pub fn use_broadcast_products(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, summing_nothing, |model, id, op| {
        let node = model.node(id);
        let mut patch = TypedModelPatch::new("einsum_as_broadcast_product");
        let taps = patch.taps(model, &node.inputs)?;
        let output: Vec<char> = op.axes.axes(InOut::Out(0)).map(|a| a.repr).collect();
        let mut wires = tvec![];
        for (slot, tap) in taps.into_iter().enumerate() {
            let input: Vec<char> = op.axes.axes(InOut::In(slot)).map(|a| a.repr).collect();
            let name = format!("{}.input{slot}", node.name);
            wires.push(in_output_order(&mut patch, &name, tap, input, &output)?);
        }
        for slot in 0..2 {
            let name = format!("{}.input{slot}.tiled", node.name);
            wires[slot] = tiled_if_constant(&mut patch, &name, wires[slot], wires[1 - slot])?;
        }
        let product = patch.wire_node(format!("{}.product", node.name), mul(), &wires)?;
        patch.shunt_outside(model, id.into(), product[0])?;
        Ok(patch)
    })
}

/// `wire`, whose axes are `axes`, with unit axes added for the `output` axes it lacks and its
/// axes moved into `output`'s order.
fn in_output_order(
    patch: &mut TypedModelPatch,
    name: &str,
    mut wire: OutletId,
    mut axes: Vec<char>,
    output: &[char],
) -> TractResult<OutletId> {
    // Each missing axis goes in at its output position (valid: every output axis before it
    // is already there), then the moves sort the axes into the output's order.
    for (at, &axis) in output.iter().enumerate() {
        if !axes.contains(&axis) {
            wire = patch.wire_node(format!("{name}.add_{axis}"), AxisOp::Add(at), &[wire])?[0];
            axes.insert(at, axis);
        }
    }
    for (at, &axis) in output.iter().enumerate() {
        let from = axes.iter().position(|&a| a == axis).unwrap_or(at);
        if from != at {
            wire = patch.wire_node(
                format!("{name}.move_{axis}"),
                AxisOp::Move(from, at),
                &[wire],
            )?[0];
            let moved = axes.remove(from);
            axes.insert(at, moved);
        }
    }
    Ok(wire)
}

/// `wire` broadcast over the trailing axes of known size of `other`, if it is a constant.
///
/// Why: tract multiplies by a constant that spans the last axes of the other operand
/// (`[1, 1, d, h]` against `[b, t, d, h]`) in one vector loop per block, but by one that spans
/// fewer (`[1, 1, 1, h]`, the head scale as written) in its generic broadcasting loop, which
/// took 0.14 ms per block of SophonAK4. The constant is tiled once, at load time.
fn tiled_if_constant(
    patch: &mut TypedModelPatch,
    name: &str,
    wire: OutletId,
    other: OutletId,
) -> TractResult<OutletId> {
    let fact = patch.outlet_fact(wire)?;
    if fact.konst.is_none() {
        return Ok(wire);
    }
    let mut shape = fact.shape.to_tvec();
    let other = &patch.outlet_fact(other)?.shape;
    for (dim, other) in shape.iter_mut().zip(other.iter()).rev() {
        let Ok(size) = other.to_usize() else {
            break;
        };
        if dim.is_one() {
            *dim = size.into();
        }
    }
    if shape == fact.shape.to_tvec() {
        return Ok(wire);
    }
    let tile = MultiBroadcastTo {
        shape: shape.into(),
    };
    Ok(patch.wire_node(name, tile, &[wire])?[0])
}

/// If node `id` is an `EinSum` [`use_broadcast_products`] replaces, that op.
fn summing_nothing(model: &TypedModel, id: usize) -> TractResult<Option<EinSum>> {
    let node = model.node(id);
    let Some(op) = node.op_as::<EinSum>() else {
        return Ok(None);
    };
    let mut types = node
        .inputs
        .iter()
        .chain([&OutletId::from(id)])
        .map(|outlet| model.outlet_fact(*outlet).map(|f| f.datum_type))
        .collect::<TractResult<Vec<_>>>()?
        .into_iter();
    let float = op.operating_dt.is_float() && types.all(|dt| dt == op.operating_dt);
    let elementwise = |axis: &Axis| {
        axis.outputs[0].len() == 1 && axis.inputs.iter().all(|positions| positions.len() <= 1)
    };
    let plain = op.q_params.is_none() && node.inputs.len() == 2 && node.outputs.len() == 1;
    let replaceable = plain && float && op.axes.iter_all_axes().all(elementwise);
    Ok(replaceable.then(|| op.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{run, values};

    /// `einsum(equation, a, b)` on tensors of `shapes`, as a model.
    fn einsum_model(equation: &str, shapes: [&[usize]; 2]) -> TypedModel {
        let mut model = TypedModel::default();
        let a = model.add_source("a", f32::fact(shapes[0])).unwrap();
        let b = model.add_source("b", f32::fact(shapes[1])).unwrap();
        let op = EinSum {
            axes: equation.parse().unwrap(),
            operating_dt: f32::datum_type(),
            q_params: None,
        };
        let out = model.wire_node("einsum", op, &[a, b]).unwrap();
        model.select_output_outlets(&out).unwrap();
        model
    }

    fn inputs(shapes: [&[usize]; 2]) -> TVec<TValue> {
        shapes
            .iter()
            .enumerate()
            .map(|(k, shape)| {
                let n = shape.iter().product();
                let data = values(n, 20 + k as u64);
                Tensor::from_shape(shape, &data).unwrap().into_tvalue()
            })
            .collect()
    }

    #[test]
    fn sophons_head_scale_is_a_transpose_and_a_product_with_tracts_bits() {
        let shapes: [&[usize]; 2] = [&[2, 5, 8, 3], &[8]];
        let plain = einsum_model("bthd,h->btdh", shapes);
        let mut replaced = plain.clone();
        assert_eq!(use_broadcast_products(&mut replaced).unwrap(), 1);
        assert!(!replaced.nodes().iter().any(|n| n.op_is::<EinSum>()));
        let input = inputs(shapes);
        let got = run(replaced, &input);
        assert_eq!(got, run(plain, &input));
        // Element (b, t, d, h) of the output is x[b, t, h, d] · c[h].
        let (x, c) = (values(240, 20), values(8, 21));
        let (b, t, d, h) = (1, 4, 2, 6);
        assert_eq!(
            got[((b * 5 + t) * 3 + d) * 8 + h],
            x[((b * 5 + t) * 8 + h) * 3 + d] * c[h]
        );
    }

    #[test]
    fn both_inputs_may_lack_axes_and_come_in_any_order() {
        let shapes: [&[usize]; 2] = [&[4, 3], &[2, 3]];
        let plain = einsum_model("ji,ki->ijk", shapes);
        let mut replaced = plain.clone();
        assert_eq!(use_broadcast_products(&mut replaced).unwrap(), 1);
        let input = inputs(shapes);
        assert_eq!(run(replaced, &input), run(plain, &input));
    }

    #[test]
    fn einsums_that_sum_are_left_to_tract() {
        for (equation, shapes) in [
            ("ik,kj->ij", [&[2, 3][..], &[3, 4][..]]),
            ("bi,bi->b", [&[2, 3][..], &[2, 3][..]]),
        ] {
            let mut model = einsum_model(equation, shapes);
            assert_eq!(use_broadcast_products(&mut model).unwrap(), 0, "{equation}");
        }
    }
}
