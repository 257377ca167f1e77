//! Chains of 1×1 convolutions (with bias and exact GELU) fused into one operator that runs
//! the whole chain on cache-sized tiles of the long axis.
//!
//! Why: ParT's pair embedding is an MLP (`Conv1d` with kernel 1, GELU, three times, then a
//! `Conv1d` to the heads) over the `P(P+1)/2` particle pairs: at P = 256 a `[N, 64, 32 896]`
//! tensor per layer. tract lowers each convolution to an einsum with axis moves, a packing
//! of its input and a separate bias add, each streaming the whole tensor through memory; that
//! was about a third of the paper-size ParT's time (BENCHMARKS.md). Here a tile of pairs goes
//! through every layer while it stays in cache, each layer one matrix product
//! (`matrixmultiply`) on top of its bias, the GELU with tract's own `erf` kernel.
//!
//! The pass reads the chain from tract's decluttered graph: an `EinSum` `NIH,OI->NOH` with a
//! constant `[O, I]` weight, optionally followed by an `Add` of a constant per-channel bias and
//! a `GeluExact`, repeated. Anything else is left to tract. Parity with tract's own evaluation
//! is a unit test here; parity of whole models with onnxruntime is the ParT parity test.

use super::rewrite::rewrite_all;
use hh4b_simd::Kernel;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::einsum::EinSum;
use tract_onnx::tract_core::ops::element_wise::ElementWiseOp;
use tract_onnx::tract_core::ops::math::Add;
use tract_onnx::tract_core::ops::nn::GeluExact;
use tract_onnx::tract_core::tract_linalg::routines::Func;

/// Columns of the long axis that go through the whole chain at once: with 64 channels a tile
/// of intermediates is 64 KiB, which stays in L2.
const TILE: usize = 256;

/// One 1×1 convolution of the chain: `y = W x + b`, then GELU if `gelu`.
#[derive(Clone)]
pub struct PointwiseLayer {
    /// Output channels.
    pub outputs: usize,
    /// Input channels.
    pub inputs: usize,
    /// `[outputs, inputs]`, row-major.
    pub weight: Arc<[f32]>,
    /// One value per output channel (zeros when the graph had no bias).
    pub bias: Arc<[f32]>,
    /// Whether an exact GELU follows.
    pub gelu: bool,
}

/// Equal when bit for bit equal (tract compares operators to merge identical nodes).
impl PartialEq for PointwiseLayer {
    fn eq(&self, other: &Self) -> bool {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        (self.outputs, self.inputs, self.gelu) == (other.outputs, other.inputs, other.gelu)
            && bits(&self.weight) == bits(&other.weight)
            && bits(&self.bias) == bits(&other.bias)
    }
}

impl Eq for PointwiseLayer {}

impl std::fmt::Debug for PointwiseLayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let gelu = if self.gelu { " + GELU" } else { "" };
        write!(f, "{}->{}{gelu}", self.inputs, self.outputs)
    }
}

/// A chain of [`PointwiseLayer`]s over `[N, C, L]` tensors (`L` the long axis).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PointwiseMlp {
    /// The layers, input first; each layer's `inputs` is the previous one's `outputs`.
    pub layers: Vec<PointwiseLayer>,
}

impl Op for PointwiseMlp {
    fn name(&self) -> StaticName {
        "PointwiseMlp".into()
    }

    fn info(&self) -> TractResult<Vec<String>> {
        Ok(vec![format!("{:?}", self.layers)])
    }

    op_as_typed_op!();
}

impl EvalOp for PointwiseMlp {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let (n, c, l) = match *input.shape() {
            [n, c, l] => (n, c, l),
            ref s => bail!("PointwiseMlp: input of shape {s:?}, expected [N, C, L]"),
        };
        let (first, last) = (self.layers.first(), self.layers.last());
        let (Some(first), Some(last)) = (first, last) else {
            bail!("PointwiseMlp without layers")
        };
        if c != first.inputs {
            bail!(
                "PointwiseMlp: {c} input channels, its first layer takes {}",
                first.inputs
            );
        }
        let x = input.try_as_plain_ram()?.as_slice::<f32>()?;
        // A tract tensor, not a `Vec`: tract's kernels take aligned buffers, and some of them
        // (reductions) sum in an order that depends on where an unaligned buffer starts.
        let mut output = Tensor::zero::<f32>(&[n, last.outputs, l])?;
        let mut plain_out = output.try_as_plain_ram_mut()?;
        let out = plain_out.as_slice_mut::<f32>()?;
        let erf = Func::Erf.ew_f32()?;
        let widest = self.layers.iter().map(|k| k.outputs).max().unwrap_or(0);
        let mut buffers = [vec![0f32; widest * TILE], vec![0f32; widest * TILE]];
        hh4b_simd::run(Items {
            mlp: self,
            x,
            out,
            shape: [c, l, last.outputs],
            buffers: &mut buffers,
            erf: &*erf,
        })?;
        drop(plain_out);
        Ok(tvec!(output.into_tvalue()))
    }
}

/// Every item of one evaluation, tile by tile, as a [`Kernel`] compiled for the CPU's widest
/// vectors: the bias rows and the GELU around the products (`matrixmultiply` and tract's
/// `erf` pick their own kernels), the same bits on each.
struct Items<'a> {
    mlp: &'a PointwiseMlp,
    x: &'a [f32],
    out: &'a mut [f32],
    /// Input channels, columns, output channels.
    shape: [usize; 3],
    buffers: &'a mut [Vec<f32>; 2],
    erf: &'a dyn tract_onnx::tract_core::tract_linalg::element_wise::ElementWise<f32>,
}

impl Kernel for Items<'_> {
    type Output = TractResult<()>;

    #[inline(always)]
    fn run(self) -> TractResult<()> {
        let [c, l, outputs] = self.shape;
        for (x, out) in self
            .x
            .chunks_exact(c * l)
            .zip(self.out.chunks_exact_mut(outputs * l))
        {
            for start in (0..l).step_by(TILE) {
                let width = TILE.min(l - start);
                self.mlp
                    .tile(x, out, l, start, width, self.buffers, self.erf)?;
            }
        }
        Ok(())
    }
}

impl PointwiseMlp {
    /// Columns `start..start + width` of one item: `x` is `[C, l]`, `out` is `[C_out, l]`;
    /// the layers in between write to the two scratch buffers in turn.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn tile(
        &self,
        x: &[f32],
        out: &mut [f32],
        l: usize,
        start: usize,
        width: usize,
        buffers: &mut [Vec<f32>; 2],
        erf: &dyn tract_onnx::tract_core::tract_linalg::element_wise::ElementWise<f32>,
    ) -> TractResult<()> {
        let [ping, pong] = buffers;
        let count = self.layers.len();
        for (k, layer) in self.layers.iter().enumerate() {
            // Layer k reads what layer k - 1 wrote (the input's tile for the first), and
            // writes the other buffer (the output's tile for the last).
            let (read, write) = if k % 2 == 0 {
                (&*pong, &mut *ping)
            } else {
                (&*ping, &mut *pong)
            };
            let (src, src_stride) = if k == 0 {
                (&x[start..], l)
            } else {
                (&read[..], width)
            };
            let (dst, dst_stride) = if k + 1 == count {
                (&mut out[start..], l)
            } else {
                (&mut write[..], width)
            };
            apply_layer(layer, src, src_stride, dst, dst_stride, width, erf)?;
        }
        Ok(())
    }
}

/// `dst[o, j] = gelu?(b[o] + Σ_i W[o, i] src[i, j])` for `j < width`, rows `src_stride` and
/// `dst_stride` apart.
#[inline(always)]
fn apply_layer(
    layer: &PointwiseLayer,
    src: &[f32],
    src_stride: usize,
    dst: &mut [f32],
    dst_stride: usize,
    width: usize,
    erf: &dyn tract_onnx::tract_core::tract_linalg::element_wise::ElementWise<f32>,
) -> TractResult<()> {
    let (m, k) = (layer.outputs, layer.inputs);
    let needed = |rows: usize, stride: usize| (rows - 1) * stride + width;
    if layer.weight.len() != m * k
        || layer.bias.len() != m
        || src.len() < needed(k, src_stride)
        || dst.len() < needed(m, dst_stride)
    {
        bail!("PointwiseMlp: buffers too small for layer {layer:?}");
    }
    for (o, &b) in layer.bias.iter().enumerate() {
        dst[o * dst_stride..o * dst_stride + width].fill(b);
    }
    // SAFETY: the checks above keep every element sgemm reads (rows of `src`, `weight`) and
    // writes (rows of `dst`) inside its slice; `src` and `dst` never overlap (distinct
    // buffers, see `PointwiseMlp::tile`).
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            width,
            1.0,
            layer.weight.as_ptr(),
            k as isize,
            1,
            src.as_ptr(),
            src_stride as isize,
            1,
            1.0,
            dst.as_mut_ptr(),
            dst_stride as isize,
            1,
        );
    }
    if layer.gelu {
        let mut scaled = vec![0f32; width];
        for o in 0..m {
            let row = &mut dst[o * dst_stride..o * dst_stride + width];
            for (s, x) in scaled.iter_mut().zip(row.iter()) {
                *s = *x * std::f32::consts::FRAC_1_SQRT_2;
            }
            erf.run(&mut scaled)?;
            for (x, e) in row.iter_mut().zip(&scaled) {
                *x = (*x * 0.5) * (*e + 1.0);
            }
        }
    }
    Ok(())
}

impl TypedOp for PointwiseMlp {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let shape = &inputs[0].shape;
        let (Some(last), 3) = (self.layers.last(), shape.rank()) else {
            bail!("PointwiseMlp needs layers and a rank-3 input, got {shape:?}");
        };
        let out = tvec![shape[0].clone(), last.outputs.to_dim(), shape[2].clone()];
        Ok(tvec!(f32::fact(out)))
    }
}

/// Replaces every chain of 1×1 convolutions (as tract declutters them) in `model` by one
/// [`PointwiseMlp`]; returns how many chains it replaced.
pub fn fuse_pointwise_mlps(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, chain_from, |model, first, (last, layers)| {
        let node = model.node(first);
        let mut patch = TypedModelPatch::new("fuse_pointwise_mlp");
        let tap = patch.tap_model(model, node.inputs[0])?;
        let name = format!("{}.pointwise_mlp", node.name);
        let wire = patch.wire_node(name, PointwiseMlp { layers }, &[tap])?;
        patch.shunt_outside(model, last.into(), wire[0])?;
        Ok(patch)
    })
}

/// The chain of layers starting at node `id` if it is an einsum of a layer: its last node and
/// the layers. [`rewrite_all`] tries nodes in evaluation order, so the first einsum of a
/// chain is found before the ones following it.
fn chain_from(model: &TypedModel, id: usize) -> TractResult<Option<(usize, Vec<PointwiseLayer>)>> {
    let Some((mut last, layer)) = layer_at(model, id)? else {
        return Ok(None);
    };
    let mut layers = vec![layer];
    while let Some(next) = single_successor(model, last) {
        match layer_at(model, next)? {
            Some((end, layer)) if layer.inputs == layers[layers.len() - 1].outputs => {
                layers.push(layer);
                last = end;
            }
            _ => break,
        }
    }
    Ok(Some((last, layers)))
}

/// The layer whose einsum is node `id`: the node ending it (the einsum, its bias `Add` or the
/// `GeluExact`) and its parameters.
fn layer_at(model: &TypedModel, id: usize) -> TractResult<Option<(usize, PointwiseLayer)>> {
    let node = model.node(id);
    let Some(einsum) = node.op_as::<EinSum>() else {
        return Ok(None);
    };
    if einsum.axes.to_string() != "NIH,OI->NOH"
        || einsum.q_params.is_some()
        || einsum.operating_dt != f32::datum_type()
        || node.inputs.len() != 2
        || model.outlet_fact(node.inputs[0])?.datum_type != f32::datum_type()
    {
        return Ok(None);
    }
    let Some(weight) = model.outlet_fact(node.inputs[1])?.konst.clone() else {
        return Ok(None);
    };
    let [outputs, inputs] = *weight.shape() else {
        return Ok(None);
    };
    if weight.datum_type() != f32::datum_type() {
        return Ok(None);
    }
    let mut layer = PointwiseLayer {
        outputs,
        inputs,
        weight: weight.try_as_plain_ram()?.as_slice::<f32>()?.into(),
        bias: vec![0f32; outputs].into(),
        gelu: false,
    };
    let mut end = id;
    if let Some((add, bias)) = single_successor(model, end)
        .map(|s| bias_add(model, end, s, outputs))
        .transpose()?
        .flatten()
    {
        layer.bias = bias;
        end = add;
    }
    if let Some(gelu) = single_successor(model, end).filter(|&s| {
        model
            .node(s)
            .op_as::<ElementWiseOp>()
            .is_some_and(|op| op.0.is::<GeluExact>())
    }) {
        layer.gelu = true;
        end = gelu;
    }
    Ok(Some((end, layer)))
}

/// If node `id` adds a constant per-channel bias (shape `[1, O, 1]` or `[O, 1]`) to the
/// output of node `from`: the node and the bias.
fn bias_add(
    model: &TypedModel,
    from: usize,
    id: usize,
    outputs: usize,
) -> TractResult<Option<(usize, Arc<[f32]>)>> {
    let node = model.node(id);
    if !node
        .op_as::<TypedBinOp>()
        .is_some_and(|op| op.0.is::<Add>())
        || node.inputs.len() != 2
    {
        return Ok(None);
    }
    let other = if node.inputs[0].node == from {
        node.inputs[1]
    } else {
        node.inputs[0]
    };
    let Some(bias) = model.outlet_fact(other)?.konst.clone() else {
        return Ok(None);
    };
    let per_channel = match bias.shape() {
        [1, o, 1] | [o, 1] => *o == outputs,
        _ => false,
    };
    if !per_channel || bias.datum_type() != f32::datum_type() {
        return Ok(None);
    }
    Ok(Some((
        id,
        bias.try_as_plain_ram()?.as_slice::<f32>()?.into(),
    )))
}

/// The only node reading node `id`'s single output, if there is exactly one.
fn single_successor(model: &TypedModel, id: usize) -> Option<usize> {
    match model.node(id).outputs.as_slice() {
        [output] if output.successors.len() == 1 => Some(output.successors[0].node),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{max_difference, run, tiny_part, tiny_part_inputs, values};

    #[test]
    fn a_layer_is_bias_plus_product_then_gelu_on_strided_rows() {
        let layer = PointwiseLayer {
            outputs: 3,
            inputs: 2,
            weight: vec![1.0, 2.0, -1.0, 0.5, 0.0, 3.0].into(),
            bias: vec![0.5, -1.0, 2.0].into(),
            gelu: true,
        };
        // Two input rows 5 apart, 4 columns used; output rows 6 apart.
        let src = values(2 * 5, 7);
        let mut dst = vec![f32::NAN; 3 * 6];
        let erf = Func::Erf.ew_f32().unwrap();
        apply_layer(&layer, &src, 5, &mut dst, 6, 4, &*erf).unwrap();
        for o in 0..3 {
            for j in 0..4 {
                let y = layer.bias[o]
                    + layer.weight[2 * o] * src[j]
                    + layer.weight[2 * o + 1] * src[5 + j];
                let gelu = 0.5 * y * (1.0 + erf_reference(y / 2f32.sqrt()));
                let got = dst[o * 6 + j];
                assert!(
                    (got - gelu).abs() < 1e-5,
                    "row {o} col {j}: {got} vs {gelu}"
                );
            }
            // Columns past the tile are not touched.
            assert!(dst[o * 6 + 4].is_nan() && dst[o * 6 + 5].is_nan());
        }
        let err = apply_layer(&layer, &src[..6], 5, &mut dst, 6, 4, &*erf).unwrap_err();
        assert!(err.to_string().contains("too small"), "{err}");
    }

    #[test]
    fn items_get_the_same_bits_on_every_instruction_set() {
        let layer = |outputs, inputs, seed| PointwiseLayer {
            outputs,
            inputs,
            weight: values(outputs * inputs, seed).into(),
            bias: values(outputs, seed + 1).into(),
            gelu: true,
        };
        let mlp = PointwiseMlp {
            layers: vec![layer(5, 3, 1), layer(2, 5, 3)],
        };
        // Two items of 300 columns: a full tile and a part of one each.
        let x = values(2 * 3 * 300, 5);
        let erf = Func::Erf.ew_f32().unwrap();
        let run = |isa| {
            let mut out = vec![0f32; 2 * 2 * 300];
            let mut buffers = [vec![0f32; 5 * TILE], vec![0f32; 5 * TILE]];
            let items = Items {
                mlp: &mlp,
                x: &x,
                out: &mut out,
                shape: [3, 300, 2],
                buffers: &mut buffers,
                erf: &*erf,
            };
            hh4b_simd::run_on(isa, items).unwrap();
            out
        };
        hh4b_simd::same_on_every_isa(run);
    }

    /// erf by its Taylor series (enough terms for |x| < 3).
    fn erf_reference(x: f32) -> f32 {
        let x = x as f64;
        let (mut term, mut sum) = (x, x);
        for n in 1..80 {
            term *= -x * x / n as f64;
            sum += term / (2 * n + 1) as f64;
        }
        (sum * 2.0 / std::f64::consts::PI.sqrt()) as f32
    }

    #[test]
    fn the_tiny_parts_pair_embedding_fuses_and_matches_tract() {
        let plain = tiny_part();
        let mut fused = plain.clone();
        assert_eq!(fuse_pointwise_mlps(&mut fused).unwrap(), 1);
        let mlp = fused
            .nodes()
            .iter()
            .find_map(|n| n.op_as::<PointwiseMlp>())
            .unwrap();
        let gelus: Vec<bool> = mlp.layers.iter().map(|l| l.gelu).collect();
        assert_eq!(gelus, [true, true, true, false], "{:?}", mlp.layers);
        assert_eq!(mlp.layers[0].inputs, 4, "the four pair features");
        // 2 events of 37 particles: 703 pairs, two full tiles and a partial one.
        let inputs = tiny_part_inputs(2, 37);
        let worst = max_difference(&run(plain, &inputs), &run(fused, &inputs));
        assert!(worst < 1e-5, "worst difference {worst}");
    }
}
