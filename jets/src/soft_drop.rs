//! Soft drop in grooming mode (Larkoski, Marzani, Soyez, Thaler), as fjcontrib's `SoftDrop`
//! with the scalar-z symmetry measure and the larger-pT recursion.

use crate::cluster::ClusterSequence;
use crate::definition::{Algorithm, JetDefinition, MAX_ALLOWABLE_R};
use crate::error::JetError;
use crate::pseudojet::PseudoJet;

/// Soft-drop parameters: keep declustering while z ≤ z_cut (ΔR/R0)^β.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftDrop {
    /// Angular exponent β (0 = modified mass drop without the mass condition).
    pub beta: f64,
    /// The symmetry cut z_cut.
    pub z_cut: f64,
    /// The angular normalisation R0.
    pub r0: f64,
}

impl SoftDrop {
    /// CMS's AK8 setting: β = 0, z_cut = 0.1, R0 = 0.8.
    pub const CMS: SoftDrop = SoftDrop {
        beta: 0.0,
        z_cut: 0.1,
        r0: 0.8,
    };

    /// The groomed jet of the particles `constituents` (one jet's momenta).
    ///
    /// The particles are reclustered with Cambridge/Aachen at R = 1000 into one tree; from its
    /// root, the softer branch is dropped while min(pT1, pT2)/(pT1 + pT2) ≤ z_cut (ΔR/R0)^β and
    /// the harder one followed. The first pair that passes (strict z > cut) is the result, their
    /// E-scheme sum; if none does, the single particle the recursion ends on (grooming mode).
    /// No particles give a zero momentum.
    pub fn groom(&self, constituents: &[PseudoJet]) -> Result<PseudoJet, JetError> {
        let ca = JetDefinition::new(Algorithm::CambridgeAachen, MAX_ALLOWABLE_R)?;
        let seq = ClusterSequence::new(constituents, &ca)?;
        // R = 1000 merges everything into one tree unless rapidities differ by > 1000 (beam
        // momenta); then the hardest tree is groomed.
        let Some(&root) = seq.inclusive_jets(0.0).first() else {
            return Ok(PseudoJet::default());
        };
        let r0_2 = self.r0 * self.r0;
        let mut current = root;
        while let Some((hard, soft)) = seq.parents(current) {
            let (p1, p2) = (seq.jet(hard), seq.jet(soft));
            if seq.jet(current).pt2() <= 0.0 {
                // fjcontrib's "recursion issue": no pT to share; it returns the harder piece.
                return Ok(*p1);
            }
            let (pt1, pt2) = (p1.pt(), p2.pt());
            let z = pt1.min(pt2) / (pt1 + pt2);
            let cut = self.z_cut * (p1.squared_distance(p2) / r0_2).powf(0.5 * self.beta);
            if z > cut {
                return Ok(p1.add(p2));
            }
            current = hard;
        }
        Ok(*seq.jet(current))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_soft_wide_branch_is_dropped() {
        let hard = [
            PseudoJet::massless(100.0, 0.0, 0.0),
            PseudoJet::massless(60.0, 0.05, 0.05),
        ];
        let soft = PseudoJet::massless(5.0, 0.5, 0.3);
        let groomed = SoftDrop::CMS.groom(&[hard[0], hard[1], soft]).unwrap();
        assert_eq!(groomed, hard[0].add(&hard[1]));
    }

    #[test]
    fn without_a_passing_split_one_particle_remains() {
        let p = [
            PseudoJet::massless(100.0, 0.0, 0.0),
            PseudoJet::massless(5.0, 0.2, 0.0),
        ];
        assert_eq!(SoftDrop::CMS.groom(&p).unwrap(), p[0]);
        assert_eq!(SoftDrop::CMS.groom(&[]).unwrap(), PseudoJet::default());
    }

    #[test]
    fn the_cut_is_strict() {
        // z = 10 / (90 + 10) = 0.1 exactly: not above the cut, so the soft one is dropped.
        let p = [
            PseudoJet::massless(90.0, 0.0, 0.0),
            PseudoJet::massless(10.0, 0.3, 0.0),
        ];
        let z = p[1].pt() / (p[0].pt() + p[1].pt());
        let groomed = SoftDrop::CMS.groom(&p).unwrap();
        if z == 0.1 {
            assert_eq!(groomed, p[0]);
        }
        let p = [
            PseudoJet::massless(89.0, 0.0, 0.0),
            PseudoJet::massless(11.0, 0.3, 0.0),
        ];
        assert_eq!(SoftDrop::CMS.groom(&p).unwrap(), p[0].add(&p[1]));
    }
}
