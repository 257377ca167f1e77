//! The jet-based baselines the jet-free analysis is compared with (Supplementary Material,
//! "Reproduction of the CMS resolved and boosted analyses"): `ResolvedPairing` (four b-tagged
//! AK4 jets paired into two Higgs candidates by d_HH) and `BoostedSelection` (two
//! soft-drop large-R jets and D_bb(j1) + D_bb(j2)).

pub mod boosted_selection;
pub mod resolved_pairing;

pub use boosted_selection::BoostedSelection;
pub use resolved_pairing::ResolvedPairing;
