//! Physics and I/O modules of hh4b, and the registry that names them for configs.

pub mod baselines;
pub mod boost_proxy;
pub mod btag;
pub mod column_summary;
pub mod cut;
pub mod histograms;
pub mod io;
pub mod jets;
pub mod massfit;
pub mod multiplicity;
pub mod part;
pub mod plot;
pub mod scalar_pt_sum;
mod transverse_momenta;
pub mod trigger;

use hh4b_framework::Registry;

/// What a model module (`ParTClassifier`, `SophonAK4`) says to the former `batch_size` key.
const RENAMED_BATCH_SIZE: &str = "batch_size is now items_per_call: the events (jets) per \
     model call; the job's events per batch are [process] batch_size";

/// Every module type of this crate, by the name configs use.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_source::<io::DelphesSource>();
    r.add_source::<io::ParquetSource>();
    r.add_source::<io::RootSource>();
    r.add_source::<io::ToySource>();
    r.add_producer::<multiplicity::Multiplicity>();
    r.add_producer::<boost_proxy::BoostProxy>();
    r.add_producer::<scalar_pt_sum::ScalarPtSum>();
    r.add_producer::<jets::AntiKt>();
    r.add_producer::<jets::CambridgeAachen>();
    r.add_producer::<jets::Kt>();
    r.add_producer::<jets::NtupleJets>();
    r.add_producer::<btag::SophonAK4>();
    r.add_producer::<part::EventFeatures>();
    r.add_producer::<part::ParTClassifier>();
    r.add_analyzer::<btag::BTagWorkingPoints>();
    r.add_producer::<massfit::MassFit>();
    r.add_producer::<massfit::MassEnsemble>();
    r.add_producer::<massfit::DiagonalCorrection>();
    r.add_producer::<baselines::ResolvedPairing>();
    r.add_producer::<baselines::BoostedSelection>();
    r.add_filter::<cut::Cut>();
    r.add_filter::<trigger::FourJet>();
    r.add_filter::<trigger::BTagCount>();
    r.add_filter::<trigger::BoostedTrigger>();
    r.add_analyzer::<column_summary::ColumnSummary>();
    r.add_analyzer::<massfit::DiagonalCorrectionDerive>();
    r.add_analyzer::<histograms::MassPlane>();
    r.add_analyzer::<histograms::SummedProbability>();
    r.add_analyzer::<histograms::Histogram1D>();
    r.add_output::<io::ParquetOutput>();
    r
}

#[cfg(test)]
mod tests {
    /// `hh4b describe` is the modules' manual: every type is registered once, says what it
    /// does, and documents every parameter.
    #[test]
    fn every_module_type_is_unique_and_every_parameter_documented() {
        let registry = super::registry();
        let types = registry.types();
        let mut names: Vec<&str> = types.iter().map(|t| t.name).collect();
        names.sort_unstable();
        let before = names.len();
        names.dedup();
        assert_eq!(names.len(), before, "a type name is registered twice");
        for t in types {
            assert!(!t.summary.trim().is_empty(), "{} has no summary", t.name);
            for p in t.params() {
                assert!(!p.doc.trim().is_empty(), "{}.{} has no doc", t.name, p.name);
            }
        }
    }
}
