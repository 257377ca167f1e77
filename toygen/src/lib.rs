//! `hh4b-toygen`: the toy event generator behind hh4b's embedded default data.
//!
//! It writes the columns of the paper's Delphes ntuple (PUPPI particles with impact
//! parameters, event sums, generator truth) for HH -> 4b, the variable-mass h1 h2 -> 4b
//! training signal, ZZ and ZH -> 4b, QCD multijet and all-hadronic ttbar. Every event depends
//! only on (seed, process, event number). The physics is a deliberately simple stand-in for
//! MadGraph + Pythia8 + Delphes; `docs/TOY_GENERATOR.md` lists every distribution and constant
//! and what is left out.
//!
//! ```
//! use hh4b_toygen::{Generator, Process};
//! let batch = Generator::new(Process::Hh4b, 42).generate_batch(0, 10).unwrap();
//! assert_eq!(batch.num_rows(), 10);
//! assert_eq!(batch.schema(), Generator::schema());
//! ```

mod columns;
pub mod constants;
mod decays;
mod detector;
mod event;
mod filter;
mod fragmentation;
mod generator;
mod hard;
mod heavy;
mod kinematics;
mod pileup;
mod process;
mod sampling;

pub use filter::PartonFilter;
pub use generator::Generator;
pub use process::Process;

/// Errors of the toy generator.
#[derive(Debug, thiserror::Error)]
pub enum ToyError {
    /// A process name that is not one of the known ones.
    #[error("unknown toy process '{name}' (known: {known})")]
    UnknownProcess {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// An event range whose numbers do not fit the `event` column (i64).
    #[error("event range {first_event} + {n} does not fit in the 64-bit event number")]
    EventRange {
        /// First event asked for.
        first_event: u64,
        /// Number of events asked for.
        n: usize,
    },
    /// More objects in one batch than 32-bit list offsets can index.
    #[error("batch too large for 32-bit list offsets; ask for fewer events per batch")]
    BatchTooLarge,
    /// Arrow refused to assemble the batch.
    #[error("arrow: {0}")]
    Arrow(#[from] arrow_schema::ArrowError),
}
