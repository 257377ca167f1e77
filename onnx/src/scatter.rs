//! A faster `ScatterND` (no reduction) substituted for tract's own in every loaded model.
//!
//! Why: ParT's pair embedding writes its `P(P+1)/2` pair values into the `[N, heads, P, P]`
//! attention bias with two `ScatterND`s whose index tuples address single elements (about
//! 10⁶ tuples per event at P = 256). tract walks each tuple with dynamic-rank array views,
//! which made these two nodes most of the run time; here a tuple is a row-major offset and a
//! `memcpy` of its slice. Same semantics (ONNX: later tuples win, negative indices count from
//! the end, out-of-range indices are errors), checked against onnxruntime by the ParT parity
//! test. Where the indices are a concatenation of broadcast coordinates, as ParT builds them,
//! [`ScatterNdByCoordinates`] reads the coordinates without the concatenated tensor.

use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::array::{
    MultiBroadcastTo, ScatterNd, ScatterReduction, TypedConcat,
};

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
        check_plain(&data, &updates)?;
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

/// One coordinate of every index tuple: the tuple at row-major position `m` of the index
/// space reads `values[offset + Σ_d m_d · strides[d]]` (a stride of 0 broadcasts).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Coordinate<'a> {
    /// Where the coordinate's values are.
    pub values: &'a [i64],
    /// The first tuple's value.
    pub offset: usize,
    /// One stride per axis of the index space.
    pub strides: Vec<usize>,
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
    if tuple == 0 || idx.len() % tuple != 0 {
        return Err(format!(
            "index tuples of {tuple} coordinates for data of rank {}",
            shape.len()
        ));
    }
    let count = idx.len() / tuple;
    let coordinates: Vec<Coordinate> = (0..tuple)
        .map(|k| Coordinate {
            values: idx,
            offset: k,
            strides: vec![tuple],
        })
        .collect();
    scatter_by_coordinates(data, shape, elem, &[count], &coordinates, updates)
}

/// Writes `updates` into `data` (row-major, `shape`, `elem` bytes per element): the tuple at
/// each position of the index space `space` takes one coordinate from each of `coordinates`
/// (addressing the leading axes) and copies one slice of the trailing axes. Tuples are
/// written in row-major order of the space (later ones win, as ONNX says).
pub fn scatter_by_coordinates(
    data: &mut [u8],
    shape: &[usize],
    elem: usize,
    space: &[usize],
    coordinates: &[Coordinate],
    updates: &[u8],
) -> Result<(), String> {
    let tuple = coordinates.len();
    if tuple == 0 || tuple > shape.len() {
        return Err(format!(
            "index tuples of {tuple} coordinates for data of rank {}",
            shape.len()
        ));
    }
    let slice = shape[tuple..].iter().product::<usize>() * elem;
    let count = space.iter().product::<usize>();
    if updates.len() != count * slice || data.len() != shape.iter().product::<usize>() * elem {
        return Err(format!(
            "{count} index tuples, {} update bytes, expected {}",
            updates.len(),
            count * slice
        ));
    }
    for c in coordinates {
        let last = c.offset
            + space
                .iter()
                .zip(&c.strides)
                .map(|(d, s)| d.saturating_sub(1) * s)
                .sum::<usize>();
        if c.strides.len() != space.len() || (count > 0 && last >= c.values.len()) {
            return Err(format!(
                "a coordinate of {} values cannot cover the index space {space:?}",
                c.values.len()
            ));
        }
    }
    // Row-major strides of the addressed axes, in slices.
    let mut multipliers = vec![1usize; tuple];
    for k in (0..tuple.saturating_sub(1)).rev() {
        multipliers[k] = multipliers[k + 1] * shape[k + 1];
    }
    // The innermost axis of the space runs as a plain loop. Coordinates that do not move
    // along it (ParT's event and head) add one fixed offset per outer position. The others
    // (its row and column) give one offset per tuple, computed again only when the outer
    // position reads them from elsewhere: ParT's broadcast over events and heads reuses them.
    let inner = space.last().copied().unwrap_or(1);
    let outer_axes = &space[..space.len().saturating_sub(1)];
    let mut offsets = vec![0usize; inner];
    let mut offsets_read_from: Option<Vec<usize>> = None;
    for o in 0..count.checked_div(inner).unwrap_or(0) {
        let mut fixed = 0usize;
        let mut varying = Vec::with_capacity(tuple);
        let mut bases = Vec::with_capacity(tuple);
        for (k, c) in coordinates.iter().enumerate() {
            let mut rest = o;
            let mut base = c.offset;
            for (d, &dim) in outer_axes.iter().enumerate().rev() {
                base += (rest % dim) * c.strides[d];
                rest /= dim;
            }
            match c.strides.last().copied().unwrap_or(0) {
                0 => fixed += axis_index(c.values[base], k, shape)? * multipliers[k],
                step => {
                    varying.push((k, step));
                    bases.push(base);
                }
            }
        }
        if offsets_read_from.as_ref() != Some(&bases) {
            offsets.fill(0);
            for (&(k, step), &base) in varying.iter().zip(&bases) {
                let values = coordinates[k].values[base..].iter().step_by(step);
                for (offset, &i) in offsets.iter_mut().zip(values) {
                    *offset += axis_index(i, k, shape)? * multipliers[k];
                }
            }
            offsets_read_from = Some(bases);
        }
        let updates = &updates[o * inner * slice..(o + 1) * inner * slice];
        for (&offset, update) in offsets.iter().zip(updates.chunks_exact(slice)) {
            copy_slice(data, fixed + offset, update);
        }
    }
    Ok(())
}

/// `ScatterND` (reduction `none`, plain types) whose index tuples arrive as one tensor per
/// coordinate instead of one concatenated index tensor.
///
/// Why: ParT's pair embedding builds its two `[N, heads, pairs, 4]` int64 index tensors by
/// broadcasting four coordinate tensors (event, head, row, column) and concatenating them on
/// the last axis, about 34 MB per event at P = 256, only for the scatter to read them back.
/// This operator reads the small coordinate tensors where they are, broadcasting on the fly.
/// Inputs: `data`, `updates`, then one coordinate per addressed axis, each of the index
/// tensor's rank with a trailing axis of 1 and every other axis either the index space's or 1.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ScatterNdByCoordinates;

impl Op for ScatterNdByCoordinates {
    fn name(&self) -> StaticName {
        "ScatterNdByCoordinates".into()
    }

    op_as_typed_op!();
}

impl EvalOp for ScatterNdByCoordinates {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, mut inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        if inputs.len() < 3 {
            bail!(
                "ScatterND by coordinates: {} inputs, expected at least 3",
                inputs.len()
            );
        }
        let coordinates: TVec<TValue> = inputs.drain(2..).collect();
        let (data, updates) = args_2!(inputs);
        check_plain(&data, &updates)?;
        let rank = coordinates[0].rank();
        if rank == 0 || updates.rank() < rank - 1 {
            bail!(
                "ScatterND by coordinates: coordinates of rank {rank}, updates {:?}",
                updates.shape()
            );
        }
        let space: TVec<usize> = updates.shape()[..rank - 1].into();
        let cast: TVec<Cow<Tensor>> = coordinates
            .iter()
            .map(|c| c.cast_to::<i64>())
            .collect::<TractResult<_>>()?;
        let mut views = Vec::with_capacity(cast.len());
        for c in &cast {
            let dims = c.shape();
            let fits = dims.len() == rank
                && dims[rank - 1] == 1
                && dims.iter().zip(&space).all(|(d, s)| d == s || *d == 1);
            if !fits {
                bail!(
                    "ScatterND by coordinates: coordinate {dims:?} for the index space {space:?}"
                );
            }
            // Row-major strides over the index space, 0 on broadcast axes.
            let mut strides = vec![0usize; rank - 1];
            let mut stride = 1;
            for d in (0..rank - 1).rev() {
                if dims[d] != 1 {
                    strides[d] = stride;
                }
                stride *= dims[d];
            }
            views.push(Coordinate {
                values: c.try_as_plain_ram()?.as_slice::<i64>()?,
                offset: 0,
                strides,
            });
        }
        let mut data = data.into_tensor();
        let shape: TVec<usize> = data.shape().into();
        let elem = data.datum_type().size_of();
        let src = updates.try_as_plain_ram()?;
        scatter_by_coordinates(
            data.as_bytes_mut(),
            &shape,
            elem,
            &space,
            &views,
            src.as_bytes(),
        )
        .map_err(|e| format_err!("ScatterND: {e}"))?;
        Ok(tvec!(data.into_tvalue()))
    }
}

impl TypedOp for ScatterNdByCoordinates {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(inputs[0].datum_type.fact(inputs[0].shape.to_tvec())))
    }
}

/// Copies `update` into slice number `offset` of `data`, with a compile-time length for the
/// common element sizes (a 4-byte move instead of a `memcpy` call per tuple).
#[inline(always)]
fn copy_slice(data: &mut [u8], offset: usize, update: &[u8]) {
    fn fixed<const S: usize>(data: &mut [u8], offset: usize, update: &[u8]) {
        data[offset * S..(offset + 1) * S].copy_from_slice(&update[..S]);
    }
    match update.len() {
        4 => fixed::<4>(data, offset, update),
        8 => fixed::<8>(data, offset, update),
        n => data[offset * n..(offset + 1) * n].copy_from_slice(update),
    }
}

/// `i` as an index into axis `k` of `shape`, negative values counting from the end.
fn axis_index(i: i64, k: usize, shape: &[usize]) -> Result<usize, String> {
    let dim = shape[k];
    let wrapped = if i < 0 { i + dim as i64 } else { i };
    if wrapped < 0 || wrapped as usize >= dim {
        return Err(format!(
            "index {i} out of bounds for axis {k} of shape {shape:?}"
        ));
    }
    Ok(wrapped as usize)
}

fn check_plain(data: &TValue, updates: &TValue) -> TractResult<()> {
    if data.datum_type() != updates.datum_type() || !data.datum_type().is_copy() {
        bail!(
            "ScatterND: data {:?} and updates {:?} must be one plain type",
            data.datum_type(),
            updates.datum_type()
        );
    }
    Ok(())
}

/// Replaces every plain-typed, reduction-free `ScatterND` of `model`: by
/// [`ScatterNdByCoordinates`] where its indices are a last-axis concatenation of broadcast
/// coordinates, by [`FastScatterNd`] otherwise. Returns how many it replaced.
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
    rewrite_all(model, concatenated_coordinates, |model, id, coordinates| {
        let node = model.node(id);
        let name = &node.name;
        let rank = model.outlet_fact(node.inputs[1])?.rank();
        let mut patch = TypedModelPatch::new("scatter_nd_by_coordinates");
        let mut wires = tvec![
            patch.tap_model(model, node.inputs[0])?,
            patch.tap_model(model, node.inputs[2])?
        ];
        for (k, (source, add_last)) in coordinates.into_iter().enumerate() {
            let mut wire = patch.tap_model(model, source)?;
            if add_last {
                let at = patch.outlet_fact(wire)?.rank();
                wire = patch.wire_node(
                    format!("{name}.coordinate{k}.last"),
                    AxisOp::Add(at),
                    &[wire],
                )?[0];
            }
            while patch.outlet_fact(wire)?.rank() < rank {
                wire = patch.wire_node(
                    format!(
                        "{name}.coordinate{k}.lead{}",
                        patch.outlet_fact(wire)?.rank()
                    ),
                    AxisOp::Add(0),
                    &[wire],
                )?[0];
            }
            wires.push(wire);
        }
        let out = patch.wire_node(
            format!("{name}.by_coordinates"),
            ScatterNdByCoordinates,
            &wires,
        )?;
        patch.shunt_outside(model, id.into(), out[0])?;
        Ok(patch)
    })?;
    Ok(replaced)
}

/// If node `id` is a [`FastScatterNd`] whose indices are a last-axis `Concat` of one-wide
/// coordinates that are broadcasts: each coordinate before its broadcast, and whether it
/// lacks the trailing axis of 1 (the graph added it after broadcasting).
fn concatenated_coordinates(
    model: &TypedModel,
    id: usize,
) -> TractResult<Option<Vec<(OutletId, bool)>>> {
    let node = model.node(id);
    if !node.op_is::<FastScatterNd>() {
        return Ok(None);
    }
    let concat = model.node(node.inputs[1].node);
    let rank = model.outlet_fact(node.inputs[1])?.rank();
    let Some(op) = concat.op_as::<TypedConcat>() else {
        return Ok(None);
    };
    if rank == 0 || op.axis != rank - 1 {
        return Ok(None);
    }
    let mut coordinates = Vec::new();
    for input in &concat.inputs {
        let fact = model.outlet_fact(*input)?;
        if fact.rank() != rank || fact.shape[rank - 1] != 1.to_dim() {
            return Ok(None);
        }
        let producer = model.node(input.node);
        let coordinate = if producer.op_is::<MultiBroadcastTo>() {
            (producer.inputs[0], false)
        } else if producer.op_as::<AxisOp>() == Some(&AxisOp::Add(rank - 1))
            && model
                .node(producer.inputs[0].node)
                .op_is::<MultiBroadcastTo>()
        {
            (model.node(producer.inputs[0].node).inputs[0], true)
        } else {
            (*input, false)
        };
        let int = model.outlet_fact(coordinate.0)?.datum_type.is_integer();
        if !int || model.outlet_fact(coordinate.0)?.rank() + usize::from(coordinate.1) > rank {
            return Ok(None);
        }
        coordinates.push(coordinate);
    }
    Ok(Some(coordinates))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{max_difference, run, tiny_part, tiny_part_inputs};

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

    #[test]
    fn coordinates_broadcast_over_the_index_space() {
        // Index space 2 x 3 into a 2 x 3 matrix: the row is one value per space row
        // (broadcast over columns), the column one value per space column (broadcast over
        // rows): the tuple (r, c) at (r, c), i.e. a copy.
        let rows = [0i64, 1];
        let cols = [0i64, -2, 2];
        let coordinates = [
            Coordinate {
                values: &rows,
                offset: 0,
                strides: vec![1, 0],
            },
            Coordinate {
                values: &cols,
                offset: 0,
                strides: vec![0, 1],
            },
        ];
        let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_ne_bytes()).collect::<Vec<u8>>();
        let updates = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let mut data = vec![0u8; 24];
        scatter_by_coordinates(
            &mut data,
            &[2, 3],
            4,
            &[2, 3],
            &coordinates,
            &bytes(&updates),
        )
        .unwrap();
        assert_eq!(data, bytes(&updates));
        let short = [
            coordinates[0].clone(),
            Coordinate {
                values: &cols,
                offset: 1,
                ..coordinates[1].clone()
            },
        ];
        let err = scatter_by_coordinates(&mut data, &[2, 3], 4, &[2, 3], &short, &bytes(&updates))
            .unwrap_err();
        assert!(err.contains("cannot cover"), "{err}");
    }

    #[test]
    fn the_tiny_parts_pair_scatters_read_coordinates_and_match_tract() {
        let plain = tiny_part();
        let mut fast = plain.clone();
        assert_eq!(use_fast_scatters(&mut fast).unwrap(), 2);
        let by_coordinates = fast
            .nodes()
            .iter()
            .filter(|n| n.op_is::<ScatterNdByCoordinates>())
            .count();
        assert_eq!(
            by_coordinates, 2,
            "both pair scatters read their coordinates"
        );
        assert!(
            !fast.nodes().iter().any(|n| n.op_is::<TypedConcat>()
                && fast.outlet_fact(n.id.into()).unwrap().datum_type == i64::datum_type()),
            "no int64 index tensor is concatenated any more"
        );
        let inputs = tiny_part_inputs(3, 29);
        let worst = max_difference(&run(plain, &inputs), &run(fast, &inputs));
        assert!(worst < 1e-6, "worst difference {worst}");
    }
}
