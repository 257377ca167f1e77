//! The generic ONNX runner on tract, shared by every model module (SophonAK4, ParT).
//!
//! [`OnnxModel::shared`] loads a file once per process (folding exporter-made `If` nodes on
//! the way, see [`fold_if`], and running `ScatterND` with [`scatter::FastScatterNd`]); [`run_items`] feeds variable-length items at their real length,
//! batched by similar length and run in parallel with rayon.

pub mod bench;
pub mod fold_if;
pub mod model;
pub mod pointwise_mlp;
pub mod runner;
pub mod scatter;
#[cfg(test)]
mod test_models;

pub use fold_if::{FoldedIf, fold_static_ifs};
pub use model::{InputSpec, NodeTime, OnnxError, OnnxModel};
pub use runner::{Batching, SequenceItem, plan_batches, profile_items, run_items};
