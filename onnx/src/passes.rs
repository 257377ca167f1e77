//! The loader's passes over tract's decluttered graph, as a list: each rewrites what tract
//! runs slowly and says how many places it rewrote.

use super::attention::fuse_bias_attentions;
use super::bias_softmax::fuse_bias_softmaxes;
use super::einsum_mul::use_broadcast_products;
use super::elementwise::use_elementwise_binaries;
use super::layer_norm::use_last_axis_layer_norms;
use super::pointwise_mlp::fuse_pointwise_mlps;
use super::scatter::use_fast_scatters;
use super::triangle::use_triangle_indices;
use tract_onnx::prelude::*;

/// One pass of the loader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// `ScatterND` as [`FastScatterNd`](super::scatter::FastScatterNd).
    FastScatter,
    /// Chains of 1×1 convolutions as one [`PointwiseMlp`](super::pointwise_mlp::PointwiseMlp).
    PointwiseMlp,
    /// `Softmax(x + bias)` as one [`BiasSoftmax`](super::bias_softmax::BiasSoftmax).
    BiasSoftmax,
    /// Those softmaxes with the products around them as one
    /// [`BiasAttention`](super::attention::BiasAttention), one head at a time.
    BiasAttention,
    /// Layer norms as [`LastAxisLayerNorm`](super::layer_norm::LastAxisLayerNorm).
    LayerNorm,
    /// Einsums that sum over no axis as a broadcast product ([`einsum_mul`](super::einsum_mul)).
    BroadcastProduct,
    /// Sums, differences and products of two tensors, one broadcast to the other's shape, as
    /// [`ElementwiseBinary`](super::elementwise::ElementwiseBinary).
    Elementwise,
    /// `NonZero(Trilu(...))` of a matrix of one value as
    /// [`TriangleIndices`](super::triangle::TriangleIndices).
    TriangleIndices,
}

impl Pass {
    /// Every pass, in the order the loader runs them (the attention pass needs the softmaxes
    /// the one before it made).
    pub const ALL: [Pass; 8] = [
        Pass::FastScatter,
        Pass::PointwiseMlp,
        Pass::BiasSoftmax,
        Pass::BiasAttention,
        Pass::LayerNorm,
        Pass::BroadcastProduct,
        Pass::Elementwise,
        Pass::TriangleIndices,
    ];

    /// Runs the pass on `model`; returns how many places it rewrote.
    pub fn run(self, model: &mut TypedModel) -> TractResult<usize> {
        match self {
            Pass::FastScatter => use_fast_scatters(model),
            Pass::PointwiseMlp => fuse_pointwise_mlps(model),
            Pass::BiasSoftmax => fuse_bias_softmaxes(model),
            Pass::BiasAttention => fuse_bias_attentions(model),
            Pass::LayerNorm => use_last_axis_layer_norms(model),
            Pass::BroadcastProduct => use_broadcast_products(model),
            Pass::Elementwise => use_elementwise_binaries(model),
            Pass::TriangleIndices => use_triangle_indices(model),
        }
    }
}
