//! Trimming (Krohn, Thaler, Wang), as FastJet's `Filter` with kt subjets and
//! `SelectorPtFractionMin`.

use crate::cluster::ClusterSequence;
use crate::definition::{Algorithm, JetDefinition};
use crate::error::JetError;
use crate::pseudojet::PseudoJet;

/// Trimming parameters: kt subjets of radius `r_sub`, kept if pT ≥ `pt_fraction` × jet pT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trimming {
    /// Subjet radius.
    pub r_sub: f64,
    /// The fraction of the jet's pT a subjet needs.
    pub pt_fraction: f64,
}

impl Trimming {
    /// CMS's boosted-trigger setting: kt subjets R = 0.2, 3% of the jet pT.
    pub const CMS: Trimming = Trimming {
        r_sub: 0.2,
        pt_fraction: 0.03,
    };

    /// The trimmed jet of `jet` made of the particles `constituents`: the E-scheme sum of the
    /// kt subjets with pT² ≥ f² pT²(jet) (FastJet's comparison, inclusive), zero if none passes.
    pub fn trim(&self, jet: &PseudoJet, constituents: &[PseudoJet]) -> Result<PseudoJet, JetError> {
        let kt = JetDefinition::new(Algorithm::Kt, self.r_sub)?;
        let seq = ClusterSequence::new(constituents, &kt)?;
        let cut2 = self.pt_fraction * self.pt_fraction * jet.pt2();
        let kept = seq
            .inclusive_jets(0.0)
            .into_iter()
            .map(|id| *seq.jet(id))
            .filter(|s| s.pt2() >= cut2);
        Ok(kept.fold(PseudoJet::default(), |sum, s| sum.add(&s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn soft_subjets_are_removed() {
        let p = [
            PseudoJet::massless(100.0, 0.0, 0.0),
            PseudoJet::massless(80.0, 0.5, 0.0),
            PseudoJet::massless(2.0, -0.4, 0.4),
        ];
        let jet = p.iter().fold(PseudoJet::default(), |s, q| s.add(q));
        let trimmed = Trimming::CMS.trim(&jet, &p).unwrap();
        let expected = p[0].add(&p[1]);
        assert!((trimmed.m() - expected.m()).abs() < 1e-9);
        assert!(trimmed.m() < jet.m());
    }

    #[test]
    fn no_particles_trim_to_zero() {
        let t = Trimming::CMS.trim(&PseudoJet::default(), &[]).unwrap();
        assert_eq!(t, PseudoJet::default());
    }
}
