//! Attention with an additive bias, `softmax(Q Kᵀ + bias) V`, as one operator per head.
//!
//! Why: in every ParT particle block tract runs the scores `Q Kᵀ`, the softmax with the
//! pair bias ([`BiasSoftmax`](super::bias_softmax::BiasSoftmax)) and the product with `V` as
//! three operators, each streaming the `[N, heads, P, P]` score tensor (4 MB per event at
//! P = 256) through memory, and it packs that tensor again for the second product. With a
//! head dimension of 16 both products are thin, so this traffic, not the arithmetic, set
//! their speed (under half of tract's rate on the block's other matrix products). Here one
//! head's `P × P` scores are made, biased, normalised and multiplied by `V` while they stay
//! in cache (`matrixmultiply`, which reads `Q`, `K` and `V` through their strides where
//! they are, and tract's softmax kernels).
//!
//! The pass reads the pattern from tract's decluttered graph by the roles of the einsums'
//! axes, not by their letters: an `EinSum` whose output is `[batch, head, query, key]`
//! (contracting one depth axis of `Q` and `K`; other axes of size 1), read only by a
//! `BiasSoftmax`, read only by an `EinSum` contracting the keys with `V`. A class block's
//! attention, whose one query (the class token) has no axis, is the same with
//! `[batch, head, key]` scores. Parity with tract's
//! own evaluation is a unit test here; parity of whole models with onnxruntime is the ParT
//! and SophonAK4 parity tests.

use super::bias_softmax::{BiasSoftmax, BiasedSoftmaxRows, full_bias};
use super::rewrite::rewrite_all;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::axes::Axis;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::einsum::EinSum;
use tract_onnx::tract_core::ops::math::Mul;

/// Which axis of a tensor holds each of the four roles of attention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Roles {
    /// The batch (event or jet) axis.
    pub batch: usize,
    /// The head axis.
    pub head: usize,
    /// The sequence axis: queries for `Q` and the output, keys for `K` and `V`. `Q` and the
    /// output of a class block have none: one query, the class token.
    pub position: Option<usize>,
    /// The feature axis within a head.
    pub depth: usize,
}

/// `softmax(scale · Q Kᵀ + bias) V` per batch item and head. Inputs: `Q`, `K`, `bias`, `V`;
/// `bias` is `[batch, head, query, key]` (`[batch, head, key]` without a query axis), or
/// broadcasts to it; the others hold their roles where [`Roles`] says, with any further axes
/// of size 1. The output has rank 4 (3 without a query axis), its axes where `out` says.
#[derive(Debug, Clone)]
pub struct BiasAttention {
    /// Multiplies the scores (the pass folds constant scalings of `Q` and `K` into it).
    pub scale: f32,
    /// The roles of `Q`'s axes.
    pub q: Roles,
    /// The roles of `K`'s axes.
    pub k: Roles,
    /// The roles of `V`'s axes.
    pub v: Roles,
    /// The roles of the output's axes.
    pub out: Roles,
}

/// Equal when bit for bit equal (tract compares operators to merge identical nodes).
impl PartialEq for BiasAttention {
    fn eq(&self, other: &Self) -> bool {
        self.scale.to_bits() == other.scale.to_bits()
            && (self.q, self.k, self.v, self.out) == (other.q, other.k, other.v, other.out)
    }
}

impl Eq for BiasAttention {}

impl Roles {
    /// The sizes of `shape`'s batch, head, position (1 if none) and depth axes, `None` if it
    /// lacks one.
    fn dims(&self, shape: &[usize]) -> Option<[usize; 4]> {
        let size = |axis: usize| shape.get(axis).copied();
        Some([
            size(self.batch)?,
            size(self.head)?,
            self.position.map_or(Some(1), size)?,
            size(self.depth)?,
        ])
    }

    /// Whether the roles are distinct axes of a tensor of `rank` (so that the offsets
    /// [`BiasAttention`] computes from them stay inside the tensor).
    fn distinct_below(&self, rank: usize) -> bool {
        let mut axes: TVec<usize> = [self.batch, self.head, self.depth]
            .into_iter()
            .chain(self.position)
            .collect();
        axes.sort_unstable();
        axes.windows(2).all(|w| w[0] < w[1]) && axes.last().is_some_and(|&a| a < rank)
    }

    /// The stride of the position axis in `strides` (0 without one: a single position).
    fn position_stride(&self, strides: &[usize]) -> isize {
        self.position.map_or(0, |p| strides[p] as isize)
    }
}

impl Op for BiasAttention {
    fn name(&self) -> StaticName {
        "BiasAttention".into()
    }

    op_as_typed_op!();
}

impl EvalOp for BiasAttention {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let (q, k, bias, v) = args_4!(inputs);
        let (qs, ks, vs) = (q.shape(), k.shape(), v.shape());
        let out_rank = 3 + usize::from(self.out.position.is_some());
        let distinct = self.q.distinct_below(qs.len())
            && self.k.distinct_below(ks.len())
            && self.v.distinct_below(vs.len())
            && self.out.distinct_below(out_rank);
        if !distinct {
            bail!("BiasAttention: roles {self:?} for Q {qs:?}, K {ks:?}, V {vs:?}");
        }
        let (Some(q_dims), Some(k_dims), Some(v_dims)) =
            (self.q.dims(qs), self.k.dims(ks), self.v.dims(vs))
        else {
            bail!("BiasAttention: Q {qs:?}, K {ks:?} or V {vs:?} lacks an axis of {self:?}");
        };
        let [batch, heads, queries, depth] = q_dims;
        let [_, _, keys, _] = k_dims;
        let v_depth = v_dims[3];
        let consistent = k_dims == [batch, heads, keys, depth]
            && v_dims == [batch, heads, keys, v_depth]
            && self.q.position.is_some() == self.out.position.is_some();
        if !consistent {
            bail!("BiasAttention: Q {qs:?}, K {ks:?}, V {vs:?} do not fit {self:?}");
        }
        let with_query = |n: usize| -> TVec<usize> {
            match self.q.position {
                Some(_) => tvec![batch, heads, queries, n],
                None => tvec![batch, heads, n],
            }
        };
        let bias =
            full_bias(&bias, &with_query(keys)).map_err(|e| format_err!("BiasAttention: {e}"))?;
        let mut out_shape: TVec<usize> = tvec![0; out_rank];
        out_shape[self.out.batch] = batch;
        out_shape[self.out.head] = heads;
        if let Some(p) = self.out.position {
            out_shape[p] = queries;
        }
        out_shape[self.out.depth] = v_depth;
        // Tract tensors, not `Vec`s: tract's kernels take aligned buffers, and its reductions
        // sum in an order that depends on where a buffer starts (so on malloc, run to run).
        // tract's strides (row-major, in elements; never negative for a plain tensor).
        let strides =
            |t: &Tensor| -> TVec<usize> { t.strides().iter().map(|&s| s as usize).collect() };
        let (q_st, k_st, v_st) = (strides(&q), strides(&k), strides(&v));
        let mut output = Tensor::zero::<f32>(&out_shape)?;
        let o_st = strides(&output);
        let mut plain_out = output.try_as_plain_ram_mut()?;
        let out = plain_out.as_slice_mut::<f32>()?;
        let (qp, kp, vp) = (
            q.try_as_plain_ram()?,
            k.try_as_plain_ram()?,
            v.try_as_plain_ram()?,
        );
        let (qd, kd, vd) = (
            qp.as_slice::<f32>()?,
            kp.as_slice::<f32>()?,
            vp.as_slice::<f32>()?,
        );
        let bias = bias.try_as_plain_ram()?;
        let bias = bias.as_slice::<f32>()?;
        let softmax = BiasedSoftmaxRows::new()?;
        let mut score_tensor = Tensor::zero::<f32>(&[queries, keys])?;
        let mut plain_scores = score_tensor.try_as_plain_ram_mut()?;
        let scores = plain_scores.as_slice_mut::<f32>()?;
        if scores.is_empty() || depth == 0 || v_depth == 0 {
            drop(plain_out);
            return Ok(tvec!(output.into_tvalue()));
        }
        for b in 0..batch {
            for h in 0..heads {
                let at = |st: &[usize], r: &Roles| b * st[r.batch] + h * st[r.head];
                let (q_at, k_at, v_at, o_at) = (
                    at(&q_st, &self.q),
                    at(&k_st, &self.k),
                    at(&v_st, &self.v),
                    at(&o_st, &self.out),
                );
                // SAFETY: every element either product reads or writes is at an index below
                // its tensor's dimensions on every axis (the shapes are checked above), so
                // inside its slice; `scores` and `out` are buffers of their own.
                unsafe {
                    matrixmultiply::sgemm(
                        queries,
                        depth,
                        keys,
                        self.scale,
                        qd.as_ptr().add(q_at),
                        self.q.position_stride(&q_st),
                        q_st[self.q.depth] as isize,
                        kd.as_ptr().add(k_at),
                        k_st[self.k.depth] as isize,
                        self.k.position_stride(&k_st),
                        0.0,
                        scores.as_mut_ptr(),
                        keys as isize,
                        1,
                    );
                }
                let head_bias = &bias[(b * heads + h) * queries * keys..][..queries * keys];
                softmax.run(scores, head_bias, keys)?;
                // SAFETY: as above.
                unsafe {
                    matrixmultiply::sgemm(
                        queries,
                        keys,
                        v_depth,
                        1.0,
                        scores.as_ptr(),
                        keys as isize,
                        1,
                        vd.as_ptr().add(v_at),
                        self.v.position_stride(&v_st),
                        v_st[self.v.depth] as isize,
                        0.0,
                        out.as_mut_ptr().add(o_at),
                        self.out.position_stride(&o_st),
                        o_st[self.out.depth] as isize,
                    );
                }
            }
        }
        drop(plain_out);
        Ok(tvec!(output.into_tvalue()))
    }
}

impl TypedOp for BiasAttention {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let (q, v) = (&inputs[0].shape, &inputs[3].shape);
        let rank = 3 + usize::from(self.out.position.is_some());
        let mut shape: TVec<TDim> = tvec![0.to_dim(); rank];
        shape[self.out.batch] = q[self.q.batch].clone();
        shape[self.out.head] = q[self.q.head].clone();
        if let (Some(out), Some(q_at)) = (self.out.position, self.q.position) {
            shape[out] = q[q_at].clone();
        }
        shape[self.out.depth] = v[self.v.depth].clone();
        Ok(tvec!(f32::fact(shape)))
    }
}

/// Replaces every `Q Kᵀ` einsum → [`BiasSoftmax`] → `· V` einsum chain of `model` (each
/// read only by the next) by one [`BiasAttention`]; returns how many it replaced.
pub fn fuse_bias_attentions(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, attention_from, |model, scores, (op, inputs)| {
        let softmax = model.node(scores).outputs[0].successors[0].node;
        let product = model.node(softmax).outputs[0].successors[0].node;
        let mut patch = TypedModelPatch::new("fuse_bias_attention");
        let taps = patch.taps(model, &inputs)?;
        let name = format!("{}.bias_attention", model.node(softmax).name);
        let out = patch.wire_node(name, op, &taps)?;
        patch.shunt_outside(model, product.into(), out[0])?;
        Ok(patch)
    })
}

/// `wire` as `x · c`, `c` a constant f32 scalar (ParT scales `Q` and `K` by `D^(-1/4)` each),
/// read only by its one successor: `x` and `c`. Otherwise `wire` itself and 1.
fn unscaled(model: &TypedModel, wire: OutletId) -> TractResult<(OutletId, f32)> {
    let node = model.node(wire.node);
    let is_mul = node
        .op_as::<TypedBinOp>()
        .is_some_and(|op| op.0.is::<Mul>());
    if !is_mul || node.inputs.len() != 2 || node.outputs[0].successors.len() != 1 {
        return Ok((wire, 1.0));
    }
    let shape = &model.outlet_fact(wire)?.shape;
    for (x, c) in [(0, 1), (1, 0)] {
        let (x, c) = (node.inputs[x], model.outlet_fact(node.inputs[c])?);
        let scalar = c
            .konst
            .as_ref()
            .filter(|k| k.len() == 1 && k.datum_type() == f32::datum_type());
        if let Some(k) = scalar {
            if model.outlet_fact(x)?.shape == *shape {
                return Ok((x, k.cast_to_scalar::<f32>()?));
            }
        }
    }
    Ok((wire, 1.0))
}

/// Where an axis of a two-input, one-output einsum appears: its position in the first input,
/// the second and the output, `None` where absent.
type Slots = [Option<usize>; 3];

/// The [`Slots`] of `axis`; `None` if it appears twice in one of the tensors.
fn slots(axis: &Axis) -> Option<Slots> {
    let once = |positions: &[usize]| match positions {
        [] => Some(None),
        [p] => Some(Some(*p)),
        _ => None,
    };
    Some([
        once(axis.inputs.first()?)?,
        once(axis.inputs.get(1)?)?,
        once(axis.outputs.first()?)?,
    ])
}

/// The einsum at `id` as a two-input, one-output f32 product: the slots of its axes.
fn einsum_slots(model: &TypedModel, id: usize) -> TractResult<Option<Vec<Slots>>> {
    let node = model.node(id);
    let Some(op) = node.op_as::<EinSum>() else {
        return Ok(None);
    };
    let plain = op.q_params.is_none()
        && op.operating_dt == f32::datum_type()
        && node.inputs.len() == 2
        && op.axes.output_count() == 1
        && node.outputs[0].successors.len() == 1;
    if !plain {
        return Ok(None);
    }
    Ok(op.axes.iter_all_axes().map(slots).collect())
}

/// Whether every axis not given a role has size 1 wherever it appears, in the inputs only.
fn others_are_units(
    model: &TypedModel,
    id: usize,
    slots: &[Slots],
    roles: &[Slots],
) -> TractResult<bool> {
    let node = model.node(id);
    for s in slots.iter().filter(|s| !roles.contains(s)) {
        if s[2].is_some() {
            return Ok(false);
        }
        for (input, position) in node.inputs.iter().zip(s) {
            if let Some(p) = position {
                if model.outlet_fact(*input)?.shape[*p] != 1.to_dim() {
                    return Ok(false);
                }
            }
        }
    }
    Ok(true)
}

/// An attention chain found: the operator and its inputs (`Q` and `K` before their constant
/// scaling, `bias`, `V`).
type Found = (BiasAttention, [OutletId; 4]);

/// If node `id` starts an attention chain [`fuse_bias_attentions`] can fuse, what it found.
fn attention_from(model: &TypedModel, id: usize) -> TractResult<Option<Found>> {
    let rank = model.outlet_fact(id.into())?.rank();
    let Some(axes) = einsum_slots(model, id)?.filter(|_| rank == 3 || rank == 4) else {
        return Ok(None);
    };
    // The scores: `Q` (slot 0) and `K` (slot 1) around the output (slot 2).
    let Some((q, k, roles)) = roles_around(&axes, rank, [2, 0, 1]) else {
        return Ok(None);
    };
    if !others_are_units(model, id, &axes, &roles)? {
        return Ok(None);
    }
    // The softmax: the scores plus a bias, read only by the second product.
    let softmax = model.node(model.node(id).outputs[0].successors[0].node);
    if !softmax.op_is::<BiasSoftmax>()
        || softmax.inputs[0] != id.into()
        || softmax.outputs[0].successors.len() != 1
    {
        return Ok(None);
    }
    let product = softmax.outputs[0].successors[0].node;
    let Some(axes) = einsum_slots(model, product)? else {
        return Ok(None);
    };
    // The product: the output (slot 2) and `V` (slot 1) around the probabilities (slot 0).
    let Some((out, v, roles)) = roles_around(&axes, rank, [0, 2, 1]) else {
        return Ok(None);
    };
    let fits = model.node(product).inputs[0] == softmax.id.into()
        && model.outlet_fact(product.into())?.rank() == rank
        && others_are_units(model, product, &axes, &roles)?;
    if !fits {
        return Ok(None);
    }
    let scores = model.node(id);
    let (q_input, q_scale) = unscaled(model, scores.inputs[0])?;
    let (k_input, k_scale) = unscaled(model, scores.inputs[1])?;
    let op = BiasAttention {
        scale: q_scale * k_scale,
        q,
        k,
        v,
        out,
    };
    let inputs = [
        q_input,
        k_input,
        softmax.inputs[1],
        model.node(product).inputs[1],
    ];
    Ok(Some((op, inputs)))
}

/// The one slot `keep` accepts, if exactly one does.
fn single(axes: &[Slots], keep: impl Fn(&Slots) -> bool) -> Option<Slots> {
    let mut kept = axes.iter().filter(|s| keep(s));
    match (kept.next(), kept.next()) {
        (Some(s), None) => Some(*s),
        _ => None,
    }
}

/// The roles in one of the two einsums, read from the tensor whose axes are
/// `[batch, head, (query,) key]` (of `rank` 4, or 3 for a class token's one query): at slot
/// `reference` (the scores' output; the probabilities' input). Of the other two tensors,
/// the one at slot `queries` holds the queries (`Q`; the output) and the one at `keys` the
/// keys (`K`; `V`); batch and head are in both, the query is not in `keys`, the key is not in
/// `queries`, and one depth axis is in both but not in `reference`. Returns the roles of the
/// `queries` and `keys` tensors' axes, and the slots that have a role.
fn roles_around(
    axes: &[Slots],
    rank: usize,
    [reference, queries, keys]: [usize; 3],
) -> Option<(Roles, Roles, Vec<Slots>)> {
    let at = |p: usize| single(axes, |s| s[reference] == Some(p));
    let (batch, head, key) = (at(0)?, at(1)?, at(rank - 1)?);
    let query = if rank == 4 { Some(at(2)?) } else { None };
    let depth = single(axes, |s| {
        s[reference].is_none() && s[queries].is_some() && s[keys].is_some()
    })?;
    if key[queries].is_some() || query.is_some_and(|q| q[keys].is_some()) {
        return None;
    }
    let query_roles = Roles {
        batch: batch[queries]?,
        head: head[queries]?,
        position: query.and_then(|q| q[queries]),
        depth: depth[queries]?,
    };
    if query.is_some() && query_roles.position.is_none() {
        return None;
    }
    let key_roles = Roles {
        batch: batch[keys]?,
        head: head[keys]?,
        position: Some(key[keys]?),
        depth: depth[keys]?,
    };
    let with_roles = [batch, head, key, depth].into_iter().chain(query).collect();
    Some((query_roles, key_roles, with_roles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bias_softmax::fuse_bias_softmaxes;
    use crate::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};

    const PLAIN: Roles = Roles {
        batch: 0,
        head: 1,
        position: Some(2),
        depth: 3,
    };

    /// `BiasAttention` with every tensor in `[batch, head, position, depth]` order.
    fn plain_op(scale: f32) -> BiasAttention {
        BiasAttention {
            scale,
            q: PLAIN,
            k: PLAIN,
            v: PLAIN,
            out: PLAIN,
        }
    }

    /// `op` alone as a model over the four inputs.
    fn run_alone(
        op: BiasAttention,
        inputs: [(&[usize], &[f32]); 4],
    ) -> TractResult<(Vec<usize>, Vec<f32>)> {
        let mut model = TypedModel::default();
        let mut sources = tvec![];
        for (name, (shape, _)) in ["q", "k", "bias", "v"].iter().zip(&inputs) {
            sources.push(model.add_source(*name, f32::fact(*shape))?);
        }
        let out = model.wire_node("attention", op, &sources)?;
        model.select_output_outlets(&out)?;
        let values = inputs
            .iter()
            .map(|(shape, v)| Ok(Tensor::from_shape(shape, v)?.into_tvalue()))
            .collect::<TractResult<TVec<_>>>()?;
        let out = model.into_runnable()?.run(values)?;
        let view = out[0].to_plain_array_view::<f32>()?;
        Ok((view.shape().to_vec(), view.iter().copied().collect()))
    }

    #[test]
    fn one_head_is_softmax_of_scaled_biased_scores_times_v() {
        // Q [1, 1, 2 queries, 2], K [1, 1, 3 keys, 2], V [1, 1, 3 keys, 1] → [1, 1, 2, 1], the
        // scores scaled by 0.5.
        let (q, k, v) = (values(4, 1), values(6, 2), values(3, 3));
        let bias = [0.0f32, -1.0, 0.5, 1.0, 0.0, f32::NEG_INFINITY];
        let (shape, got) = run_alone(
            plain_op(0.5),
            [
                (&[1, 1, 2, 2], &q),
                (&[1, 1, 3, 2], &k),
                (&[1, 1, 2, 3], &bias),
                (&[1, 1, 3, 1], &v),
            ],
        )
        .unwrap();
        assert_eq!(shape, [1, 1, 2, 1]);
        for i in 0..2 {
            let z: Vec<f64> = (0..3)
                .map(|j| {
                    let dot = q[2 * i] * k[2 * j] + q[2 * i + 1] * k[2 * j + 1];
                    (0.5 * dot + bias[3 * i + j]) as f64
                })
                .collect();
            let sum: f64 = z.iter().map(|x| x.exp()).sum();
            let want: f64 = (0..3).map(|j| z[j].exp() / sum * v[j] as f64).sum();
            let diff = (got[i] as f64 - want).abs();
            assert!(diff < 1e-6, "query {i}: {got:?} vs {want}");
        }
    }

    #[test]
    fn mismatched_shapes_are_an_error_not_a_read_out_of_bounds() {
        // V has 4 keys where K has 3 (the model's facts are the inputs' shapes, so the
        // operator itself must refuse them).
        let err = run_alone(
            plain_op(1.0),
            [
                (&[1, 1, 2, 2], &[0.0; 4]),
                (&[1, 1, 3, 2], &[0.0; 6]),
                (&[1, 1, 2, 3], &[0.0; 6]),
                (&[1, 1, 4, 1], &[0.0; 4]),
            ],
        )
        .unwrap_err();
        assert!(format!("{err:?}").contains("do not fit"), "{err:?}");
        // Two roles on one axis would make offsets run past the tensor: refused.
        let mut twice = plain_op(1.0);
        twice.q.head = twice.q.batch;
        let zeros = [0.0f32; 6];
        let err = run_alone(
            twice,
            [
                (&[1, 1, 2, 2], &zeros[..4]),
                (&[1, 1, 3, 2], &zeros),
                (&[1, 1, 2, 3], &zeros),
                (&[1, 1, 3, 1], &zeros[..3]),
            ],
        )
        .unwrap_err();
        assert!(format!("{err:?}").contains("roles"), "{err:?}");
    }

    #[test]
    fn the_tiny_parts_attentions_fuse_and_match_tract() {
        let mut plain = tiny_part();
        fuse_bias_softmaxes(&mut plain).unwrap();
        let mut fused = plain.clone();
        // The two particle blocks and the class block (one query, the class token).
        assert_eq!(fuse_bias_attentions(&mut fused).unwrap(), 3);
        let class_token_queries = fused
            .nodes()
            .iter()
            .filter_map(|n| n.op_as::<BiasAttention>())
            .filter(|op| op.q.position.is_none())
            .count();
        assert_eq!(class_token_queries, 1);
        assert!(!fused.nodes().iter().any(|n| n.op_is::<BiasSoftmax>()));
        let scales: Vec<f32> = fused
            .nodes()
            .iter()
            .filter_map(|n| n.op_as::<BiasAttention>().map(|op| op.scale))
            .collect();
        // Q and K were each scaled by 8^(-1/4) (head dimension 8): folded into the scores.
        for scale in scales {
            assert!((scale - 8f32.powf(-0.5)).abs() < 1e-6, "scale {scale}");
        }
        for (n, p) in [(3, 29), (1, 1)] {
            let inputs = tiny_part_inputs(n, p);
            let worst = max_difference(&run(plain.clone(), &inputs), &run(fused.clone(), &inputs));
            assert!(worst < 1e-5, "{n} x {p}: worst difference {worst}");
        }
        // Bit for bit the same on every run: the output is an aligned tract tensor (an
        // unaligned `Vec` made later reductions depend on where it happened to start).
        let inputs = tiny_part_inputs(3, 29);
        let first = run(fused.clone(), &inputs);
        for _ in 0..8 {
            assert_eq!(run(fused.clone(), &inputs), first, "runs differ");
        }
    }
}
