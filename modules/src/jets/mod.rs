//! Jet clustering producers `AntiKt`, `CambridgeAachen`, `Kt` on the particle lists (hh4b-jets:
//! FastJet's conventions and tiled N² strategy), with optional AK8 substructure (soft drop,
//! trimming) and ghost-matched hadron flavour; `NtupleJets` exposes jets an ntuple already
//! holds as the same products.
//!
//! Hadron flavour: each B hadron of the truth lists (`gen_bhadron_{px,py,pz,energy}`) is added
//! to the clustering as a ghost, its four-momentum scaled by 1e-18 (too small to change any
//! jet). A jet that ends up holding at least one ghost has `hadron_flavour` 5, every other jet
//! 0 (c hadrons are not matched). Ghosts never count as constituents.

mod event;
mod ntuple;
mod params;
mod producer;
mod products;

pub use ntuple::{NtupleJets, NtupleJetsParams};
pub use params::{JetParams, SoftDropParams, TrimmingParams};
pub use producer::{
    AntiKt, AntiKtAlgorithm, CambridgeAachen, CambridgeAachenAlgorithm, JetAlgorithm, JetProducer,
    Kt, KtAlgorithm,
};

#[cfg(test)]
mod tests;
