//! A faster `ScatterND` (no reduction) substituted for tract's own in every loaded model.
//!
//! Why: ParT's pair embedding writes its `P(P+1)/2` pair values into the `[N, heads, P, P]`
//! attention bias with two `ScatterND`s whose index tuples address single elements (about
//! 10⁶ tuples per event at P = 256). tract walks each tuple with dynamic-rank array views,
//! which made these two nodes most of the run time; here a tuple is a row-major offset and a
//! `memcpy` of its slice. Same semantics (ONNX: later tuples win, negative indices count from
//! the end, out-of-range indices are errors), checked against onnxruntime by the ParT parity
//! test.

use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::array::{ScatterNd, ScatterReduction};

/// `ScatterND` with reduction `none` on plain (copyable) tensors, by offsets and slice copies.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FastScatterNd;

impl Op for FastScatterNd {
    fn name(&self) -> StaticName {
        "FastScatterNd".into()
    }

    op_as_typed_op!();
}

impl EvalOp for FastScatterNd {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let (data, indices, updates) = args_3!(inputs);
        if data.datum_type() != updates.datum_type() || !data.datum_type().is_copy() {
            bail!(
                "ScatterND: data {:?} and updates {:?} must be one plain type",
                data.datum_type(),
                updates.datum_type()
            );
        }
        let indices = indices.cast_to::<i64>()?;
        let tuple = indices.shape().last().copied().unwrap_or(0);
        let mut data = data.into_tensor();
        let shape: TVec<usize> = data.shape().into();
        let elem = data.datum_type().size_of();
        let idx = indices.try_as_plain_ram()?.as_slice::<i64>()?;
        let src = updates.try_as_plain_ram()?;
        scatter_bytes(
            data.as_bytes_mut(),
            &shape,
            elem,
            idx,
            tuple,
            src.as_bytes(),
        )
        .map_err(|e| format_err!("ScatterND: {e}"))?;
        Ok(tvec!(data.into_tvalue()))
    }
}

impl TypedOp for FastScatterNd {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(inputs[0].datum_type.fact(inputs[0].shape.to_tvec())))
    }
}

/// Writes `updates` into `data` (row-major, `shape`, `elem` bytes per element) at the index
/// tuples `idx` (`tuple` coordinates each, addressing the leading axes); each tuple copies one
/// slice of the trailing axes.
pub fn scatter_bytes(
    data: &mut [u8],
    shape: &[usize],
    elem: usize,
    idx: &[i64],
    tuple: usize,
    updates: &[u8],
) -> Result<(), String> {
    if tuple == 0 || tuple > shape.len() || idx.len() % tuple != 0 {
        return Err(format!(
            "index tuples of {tuple} coordinates for data of rank {}",
            shape.len()
        ));
    }
    let slice = shape[tuple..].iter().product::<usize>() * elem;
    let count = idx.len() / tuple;
    if updates.len() != count * slice || data.len() != shape.iter().product::<usize>() * elem {
        return Err(format!(
            "{count} index tuples, {} update bytes, expected {}",
            updates.len(),
            count * slice
        ));
    }
    for (t, coords) in idx.chunks_exact(tuple).enumerate() {
        let mut offset = 0usize;
        for (&i, &dim) in coords.iter().zip(shape) {
            let i = if i < 0 { i + dim as i64 } else { i };
            if i < 0 || i as usize >= dim {
                return Err(format!(
                    "index {coords:?} out of bounds for shape {shape:?}"
                ));
            }
            offset = offset * dim + i as usize;
        }
        data[offset * slice..(offset + 1) * slice]
            .copy_from_slice(&updates[t * slice..(t + 1) * slice]);
    }
    Ok(())
}

/// Replaces every plain-typed, reduction-free `ScatterND` of `model` by [`FastScatterNd`];
/// returns how many it replaced.
pub fn use_fast_scatters(model: &mut TypedModel) -> TractResult<usize> {
    let mut replaced = 0;
    for id in 0..model.nodes().len() {
        let node = &model.nodes()[id];
        let plain = node
            .op_as::<ScatterNd>()
            .is_some_and(|op| op.reduction == ScatterReduction::None);
        if plain && model.outlet_fact(node.inputs[0])?.datum_type.is_copy() {
            model.node_mut(id).op = Box::new(FastScatterNd);
            replaced += 1;
        }
    }
    Ok(replaced)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scatter(
        data: &mut [f32],
        shape: &[usize],
        idx: &[i64],
        tuple: usize,
        updates: &[f32],
    ) -> Result<(), String> {
        let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_ne_bytes()).collect::<Vec<u8>>();
        let mut d = bytes(data);
        scatter_bytes(&mut d, shape, 4, idx, tuple, &bytes(updates))?;
        for (x, b) in data.iter_mut().zip(d.chunks_exact(4)) {
            *x = f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
        }
        Ok(())
    }

    #[test]
    fn elements_rows_negative_indices_and_bounds() {
        // Full tuples address elements of a 2 x 3 matrix; the later tuple wins.
        let mut m = [0.0f32; 6];
        scatter(&mut m, &[2, 3], &[0, 2, 1, 0, 0, 2], 2, &[5.0, 6.0, 7.0]).unwrap();
        assert_eq!(m, [0.0, 0.0, 7.0, 6.0, 0.0, 0.0]);
        // One coordinate addresses rows; -1 is the last row.
        let mut m = [0.0f32; 6];
        scatter(&mut m, &[2, 3], &[-1], 1, &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(m, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let err = scatter(&mut m, &[2, 3], &[2, 0], 2, &[1.0]).unwrap_err();
        assert!(err.contains("out of bounds"), "{err}");
        assert!(
            scatter(&mut m, &[2, 3], &[0, 0], 2, &[1.0, 2.0]).is_err(),
            "too many updates"
        );
    }
}
