//! Jet definitions: the generalised-kt family and its radius.

use crate::error::JetError;
use crate::pseudojet::PseudoJet;

/// The largest radius FastJet accepts (`JetDefinition::max_allowable_R`); used to recluster a
/// whole jet into one tree.
pub const MAX_ALLOWABLE_R: f64 = 1000.0;

/// A member of the generalised-kt family: d_ij = min(pT_i^2p, pT_j^2p) ΔR²_ij / R², d_iB = pT_i^2p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Algorithm {
    /// p = 1: the kt algorithm.
    Kt,
    /// p = 0: Cambridge/Aachen (purely geometric).
    CambridgeAachen,
    /// p = −1: anti-kt.
    AntiKt,
    /// Any p (FastJet's `genkt_algorithm`).
    GenKt(f64),
}

impl Algorithm {
    /// The momentum factor pT^2p of a pseudojet, with FastJet's guards against pT = 0.
    #[inline]
    pub(crate) fn scale(&self, pt2: f64) -> f64 {
        match *self {
            Algorithm::Kt => pt2,
            Algorithm::CambridgeAachen => 1.0,
            Algorithm::AntiKt => {
                if pt2 > 1e-300 {
                    1.0 / pt2
                } else {
                    1e300
                }
            }
            Algorithm::GenKt(p) => {
                let pt2 = if p <= 0.0 && pt2 < 1e-300 {
                    1e-300
                } else {
                    pt2
                };
                pt2.powf(p)
            }
        }
    }
}

/// An algorithm with its radius R; recombination is always the E-scheme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JetDefinition {
    algorithm: Algorithm,
    radius: f64,
}

impl JetDefinition {
    /// A definition; R must be finite, positive and at most [`MAX_ALLOWABLE_R`], p finite.
    pub fn new(algorithm: Algorithm, radius: f64) -> Result<Self, JetError> {
        if !(radius.is_finite() && radius > 0.0 && radius <= MAX_ALLOWABLE_R) {
            return Err(JetError::BadRadius(radius));
        }
        if let Algorithm::GenKt(p) = algorithm
            && !p.is_finite()
        {
            return Err(JetError::BadExponent(p));
        }
        Ok(JetDefinition { algorithm, radius })
    }

    /// The algorithm.
    pub fn algorithm(&self) -> Algorithm {
        self.algorithm
    }

    /// The radius R.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The momentum factor of the distances for this pseudojet.
    #[inline]
    pub(crate) fn scale(&self, p: &PseudoJet) -> f64 {
        self.algorithm.scale(p.pt2())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_and_exponent_are_checked() {
        assert!(JetDefinition::new(Algorithm::AntiKt, 0.4).is_ok());
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY, 1000.5] {
            assert!(matches!(
                JetDefinition::new(Algorithm::Kt, r),
                Err(JetError::BadRadius(_))
            ));
        }
        assert!(JetDefinition::new(Algorithm::GenKt(f64::NAN), 0.4).is_err());
    }

    #[test]
    fn scales_guard_zero_pt() {
        assert_eq!(Algorithm::AntiKt.scale(0.0), 1e300);
        assert_eq!(Algorithm::AntiKt.scale(4.0), 0.25);
        assert_eq!(Algorithm::CambridgeAachen.scale(4.0), 1.0);
        assert_eq!(Algorithm::GenKt(0.5).scale(4.0), 2.0);
    }
}
