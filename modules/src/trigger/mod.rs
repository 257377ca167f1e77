//! Trigger emulation filters of the paper (Appendix "Physics samples and trigger selections",
//! and the training-sample section for "4j2b"): `FourJet` ("4j"), `BTagCount` ("3b", "2b") and
//! `BoostedTrigger`. Paths combine them: 4j3b = [ak4, FourJet, BTagCount(3, loose)], and so on.
//! Every threshold is a parameter, defaulting to the paper's value (the one-per-working-point
//! `BTagCount` thresholds excepted); `configs/trigger.toml` spells them out with references.

pub mod boosted;
pub mod btag_count;
pub mod four_jet;
pub(crate) mod selection;

pub use boosted::BoostedTrigger;
pub use btag_count::BTagCount;
pub use four_jet::FourJet;
