//! Reads ROOT TTrees into Arrow record batches, an entry range at a time.
//!
//! ```no_run
//! use hh4b_rootio::RootTree;
//! let tree = RootTree::open("ntuple.root", "tree")?;
//! let columns: Vec<usize> = ["part_px", "HT"].iter().filter_map(|b| tree.branch_index(b)).collect();
//! let batch = tree.read(&columns, 0, 100.min(tree.entries() as usize))?;
//! # Ok::<(), hh4b_rootio::RootError>(())
//! ```
//!
//! Branches of numbers become scalar columns; arrays counted by another branch (`float[n]`,
//! what uproot writes), fixed-size arrays and `std::vector` of numbers (what C++ ntuplers
//! write) become `List` columns, and so do the number members of a split `TClonesArray` or
//! STL collection (Delphes' `ParticleFlowCandidate.PT`, counted by `ParticleFlowCandidate_size`);
//! a `TRefArray` member (`Jet.Constituents`) becomes a list per object of the unique ids it
//! refers to, and a `TLorentzVector` member (`Jet.SoftDroppedP4[5]`) a list per object of
//! the vectors' x, y, z, t.
//! Baskets compressed with zlib, LZMA, LZ4 or ZSTD are read; every error names the file and,
//! where there is one, the branch.
//!
//! How: this crate reads the tree's metadata from the `TTree` object (`meta`, through
//! ROOT's object serialization in `streamed`), finds the baskets by walking the file's records
//! and decodes them itself ([`tree`]), so that any thread can read any entry range and only
//! the baskets it needs.

mod basket;
mod bytes;
mod compression;
pub mod error;
#[cfg(feature = "fuzzing")]
pub mod fuzzing;
pub mod layout;
mod lorentz;
mod meta;
mod read;
mod records;
mod ref_array;
mod streamed;
pub mod tree;

pub use error::{Result, RootError};
pub use layout::{Element, Layout, Shape};
pub use tree::{BranchInfo, RootTree, tree_names};

#[cfg(test)]
mod allocations;
#[cfg(test)]
mod tests;
