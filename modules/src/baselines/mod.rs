//! The jet-based baselines the jet-free analysis is compared with (Supplementary Material,
//! "Reproduction of the CMS resolved and boosted analyses"): `ResolvedPairing` (four b-tagged
//! AK4 jets paired into two Higgs candidates by d_HH).

pub mod resolved_pairing;

pub use resolved_pairing::ResolvedPairing;
