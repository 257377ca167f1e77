//! `DelphesSource`: events from Delphes output files, turned into the paper's ntuple columns.
//!
//! Reads the `Delphes` tree's split collections (`ParticleFlowCandidate`, `Particle`, `Vertex`,
//! `Event`, `Weight`) with [`RootSource`] and converts every batch, on the worker that decodes
//! it, into the columns the paper's ntupler writes (`ntupler`): the PUPPI candidates as
//! `part_*`, their sums, the truth Higgs bosons and b hadrons, the heavy bosons and tops with
//! their decays (`genpart_*`) and the process they make (`process_index`, `gen_parts`), and,
//! beyond the ntupler, the truth boson each candidate comes from (`gen_part_boson`,
//! `candidate_boson`).
//! Everything downstream (jet clustering, SophonAK4, the triggers, ParT, the fits) then runs on
//! Delphes input as it does on the toy or on ntuples.
//!
//! Where the source names the Delphes jet collections (`jets`, `fat_jets`), each candidate
//! also gets the index of the stored jet that holds it (`part_label`, `part_fjlabel`), from the
//! jets' `Constituents` references (`jet_labels`), and the stored jets come out as the
//! ntupler writes them (`jet_*`, `fj_*`: `stored_jets`), the jets with their ghost-matched
//! hadron and parton flavours (`ghost_flavour`). The chain itself re-clusters its jets from
//! the candidates.

mod candidate_boson;
mod gen_parts;
mod ghost_flavour;
mod jet_labels;
mod ntupler;
mod stored_jets;

use super::inputs::OnBadFile;
use super::root_source::{RootSource, RootSourceParams};
use hh4b_framework::arrow::datatypes::SchemaRef;
use hh4b_framework::report::SkippedFile;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use ntupler::Conversion;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

fn default_tree() -> String {
    "Delphes".into()
}

/// Parameters of [`DelphesSource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DelphesSourceParams {
    /// Delphes output files or glob patterns, read in the order given.
    #[schemars(extend("x-path" = true))]
    pub files: Vec<String>,
    /// The tree Delphes writes.
    #[serde(default = "default_tree")]
    pub tree: String,
    /// The sample's name, in the `process` column (e.g. "hh4b", "qcd").
    pub process: String,
    /// The sample's `process_index` for every event (0 QCD, 4 tt̄, 12 ZZ, 100 HH, as the
    /// paper's ntupler numbers processes: `shared/reference/NTUPLER.md` §8). Without it, each
    /// event's is counted from its generator record as the ntupler counts it, which gives −1
    /// for tt̄ (it counts the tops' Ws too, NTUPLER.md quirk 5).
    #[serde(default)]
    pub process_index: Option<i32>,
    /// The Delphes jet collection whose constituents give `part_label`: the index of the jet
    /// that holds each candidate, −1 for none (the ntupler's `jetBranch`, "JetPUPPI"), and the
    /// stored jets as `jet_pt`, `jet_eta`, `jet_phi`, `jet_energy`, `jet_mass`,
    /// `jet_nparticles`, `jet_flavor` and the ghost-matched `jet_hadronFlavor`,
    /// `jet_partonFlavor` (NTUPLER.md §5). Without it there are none of these columns.
    #[serde(default)]
    pub jets: Option<String>,
    /// Likewise the fat-jet collection of `part_fjlabel` and of `fj_pt`, `fj_eta`, `fj_phi`,
    /// `fj_energy`, `fj_mass`, `fj_nparticles`, `fj_sdmass`, `fj_trmass` (the ntupler's
    /// `fatJetBranch`, "JetPUPPIAK8").
    #[serde(default)]
    pub fat_jets: Option<String>,
    /// A file that cannot be opened or decoded: "fail" (the default) or "skip".
    #[serde(default)]
    pub on_bad_file: OnBadFile,
}

/// Reads Delphes files as the paper's ntuple columns.
pub struct DelphesSource {
    inner: RootSource,
    conversion: Arc<Conversion>,
}

impl Configurable for DelphesSource {
    const TYPE: &'static str = "DelphesSource";
    const SUMMARY: &'static str =
        "Reads Delphes output (PUPPI candidates, generator record) as the paper's ntuple columns";
    type Params = DelphesSourceParams;

    fn build(p: DelphesSourceParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let conversion = Conversion::new(&p.process, p.process_index, p.jets, p.fat_jets);
        let root = RootSourceParams {
            files: p.files,
            tree: p.tree,
            columns: Some(conversion.branches()),
            on_bad_file: p.on_bad_file,
        };
        Ok(DelphesSource {
            inner: RootSource::build(root, ctx)?,
            conversion: Arc::new(conversion),
        })
    }
}

impl Source for DelphesSource {
    fn schema(&self) -> SchemaRef {
        self.conversion.schema()
    }

    fn total_events(&self) -> Option<u64> {
        self.inner.total_events()
    }

    fn skipped_files(&self) -> Vec<SkippedFile> {
        self.inner.skipped_files()
    }

    fn parts(&self) -> Option<Vec<u64>> {
        self.inner.parts()
    }

    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        self.inner.keep_parts(parts)
    }

    fn origin(&self) -> String {
        self.inner.origin()
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        let Some(pending) = self.inner.next_batch(max_rows)? else {
            return Ok(None);
        };
        let conversion = self.conversion.clone();
        Ok(Some(pending.map(move |batch| conversion.convert(batch))))
    }
}

#[cfg(test)]
mod tests;
