//! Sequential-recombination jet clustering with FastJet's conventions, and jet substructure.
//!
//! - [`ClusterSequence`]: the generalised-kt family (anti-kt, Cambridge/Aachen, kt, any p)
//!   with E-scheme recombination, by FastJet's tiled N² strategy. Rapidity, φ, distances and tie
//!   rules follow FastJet (see [`pseudojet`] and [`cluster`]); pT_min is applied after the
//!   clustering and jets come sorted by pT, as `sorted_by_pt(cs.inclusive_jets(pt_min))`.
//! - [`SoftDrop`] (grooming mode, fjcontrib conventions) and [`Trimming`] (FastJet's `Filter`
//!   with kt subjets and a pT-fraction selector).
//!
//! ```
//! use hh4b_jets::{Algorithm, ClusterSequence, JetDefinition, PseudoJet};
//! let particles = [PseudoJet::new(50.0, 0.0, 10.0, 51.0), PseudoJet::new(20.0, 1.0, 5.0, 20.7)];
//! let ak4 = JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap();
//! let seq = ClusterSequence::new(&particles, &ak4).unwrap();
//! let jets = seq.inclusive_jets(15.0);
//! assert_eq!(jets.len(), 1);
//! assert_eq!(seq.constituents(jets[0]), vec![0, 1]);
//! ```

pub mod cluster;
pub mod definition;
pub mod error;
pub mod pseudojet;
pub mod soft_drop;
mod tiling;
pub mod trimming;

pub use cluster::ClusterSequence;
pub use definition::{Algorithm, JetDefinition, MAX_ALLOWABLE_R};
pub use error::JetError;
pub use pseudojet::PseudoJet;
pub use soft_drop::SoftDrop;
pub use trimming::Trimming;
