//! hh4b-onnx: the ONNX runner on tract that every model module (SophonAK4, ParT) shares.
//!
//! It knows nothing of events or of the framework: a model file in, items of particles (or
//! constituents) in, one row of scores per item out.
//!
//! [`OnnxModel::shared`] loads a file once per process, folding exporter-made `If` nodes on
//! the way ([`fold_if`]) and rewriting what tract runs slowly after its decluttering: faster
//! `ScatterND`s ([`scatter`]), chains of 1×1 convolutions as one operator ([`pointwise_mlp`]),
//! the attention bias added inside the softmax ([`bias_softmax`]) and that softmax run with
//! the products around it, one head at a time ([`attention`]), layer norms with vector sums
//! ([`layer_norm`]), einsums that sum over nothing as a broadcast product ([`einsum_mul`]),
//! element-wise operations of two tensors, one broadcast to the other, row by row
//! ([`elementwise`]), the pair indices of the pair embedding written out ([`triangle`]), run as
//! the list of [`passes`]. Each pass is checked against tract's own
//! graph in its unit tests.
//! [`run_items`] feeds variable-length items at their real length, batched by similar length
//! and run in parallel with rayon.

pub mod attention;
pub mod bench;
pub mod bias_softmax;
pub mod einsum_mul;
pub mod elementwise;
pub mod fold_if;
mod lanes;
pub mod layer_norm;
pub mod model;
pub mod passes;
pub mod pointwise_mlp;
mod rewrite;
pub mod runner;
pub mod scatter;
pub mod synthetic;
#[cfg(test)]
mod test_models;
pub mod triangle;

pub use fold_if::{FoldedIf, fold_static_ifs};
pub use model::{InputSpec, NodeTime, OnnxError, OnnxModel};
pub use passes::Pass;
pub use runner::{Batching, SequenceItem, plan_batches, profile_items, run_items};
pub use synthetic::synthetic_items;
