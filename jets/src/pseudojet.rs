//! Four-momenta with FastJet's kinematic conventions (rapidity, φ, mass, pseudorapidity).

use std::f64::consts::{PI, TAU};

/// The rapidity FastJet gives a massless momentum along the beam (its `MaxRap`).
pub const MAX_RAP: f64 = 1e5;

/// A four-momentum (px, py, pz, E) in GeV, combined by the E-scheme (component-wise sum).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PseudoJet {
    /// x component of the momentum.
    pub px: f64,
    /// y component of the momentum.
    pub py: f64,
    /// z (beam) component of the momentum.
    pub pz: f64,
    /// Energy.
    pub e: f64,
}

impl PseudoJet {
    /// A four-momentum from its components.
    pub fn new(px: f64, py: f64, pz: f64, e: f64) -> Self {
        PseudoJet { px, py, pz, e }
    }

    /// A massless four-momentum from transverse momentum, rapidity and azimuth.
    pub fn massless(pt: f64, rap: f64, phi: f64) -> Self {
        PseudoJet::new(
            pt * phi.cos(),
            pt * phi.sin(),
            pt * rap.sinh(),
            pt * rap.cosh(),
        )
    }

    /// Squared transverse momentum, computed as FastJet does (px² + py²).
    pub fn pt2(&self) -> f64 {
        self.px * self.px + self.py * self.py
    }

    /// Transverse momentum.
    pub fn pt(&self) -> f64 {
        self.pt2().sqrt()
    }

    /// Squared invariant mass, (E + pz)(E − pz) − pT² as in FastJet (better rounding than E² − p²).
    pub fn m2(&self) -> f64 {
        (self.e + self.pz) * (self.e - self.pz) - self.pt2()
    }

    /// Invariant mass; negative (−√−m²) for a slightly space-like momentum, as FastJet's `m()`.
    pub fn m(&self) -> f64 {
        let m2 = self.m2();
        if m2 < 0.0 { -(-m2).sqrt() } else { m2.sqrt() }
    }

    /// Azimuth in [0, 2π), 0 for a momentum along the beam (FastJet's `phi()`).
    pub fn phi(&self) -> f64 {
        let mut phi = if self.pt2() == 0.0 {
            0.0
        } else {
            self.py.atan2(self.px)
        };
        if phi < 0.0 {
            phi += TAU;
        }
        // atan2 of a tiny negative angle plus 2π can round up to 2π itself.
        if phi >= TAU {
            phi -= TAU;
        }
        phi
    }

    /// Azimuth in (−π, π] (FastJet's `phi_std()`).
    pub fn phi_std(&self) -> f64 {
        let phi = self.phi();
        if phi > PI { phi - TAU } else { phi }
    }

    /// Rapidity with FastJet's conventions: computed from p⁺/p⁻ with the mass forced
    /// non-negative; ±(MAX_RAP + |pz|) along the beam so that such momenta stay distinct.
    pub fn rap(&self) -> f64 {
        let pt2 = self.pt2();
        if pt2 == 0.0 && self.e == self.pz.abs() {
            let max_rap_here = MAX_RAP + self.pz.abs();
            return if self.pz >= 0.0 {
                max_rap_here
            } else {
                -max_rap_here
            };
        }
        let effective_m2 = self.m2().max(0.0);
        let e_plus_pz = self.e + self.pz.abs();
        let rap = 0.5 * ((pt2 + effective_m2) / (e_plus_pz * e_plus_pz)).ln();
        if self.pz > 0.0 { -rap } else { rap }
    }

    /// Pseudorapidity −ln tan(θ/2), computed as FastJet's `pseudorapidity()` (MAX_RAP on the beam).
    pub fn eta(&self) -> f64 {
        if self.px == 0.0 && self.py == 0.0 {
            return MAX_RAP;
        }
        if self.pz == 0.0 {
            return 0.0;
        }
        let mut theta = (self.pt() / self.pz).atan();
        if theta < 0.0 {
            theta += PI;
        }
        -(theta / 2.0).tan().ln()
    }

    /// The E-scheme combination of two momenta.
    pub fn add(&self, other: &PseudoJet) -> PseudoJet {
        PseudoJet {
            px: self.px + other.px,
            py: self.py + other.py,
            pz: self.pz + other.pz,
            e: self.e + other.e,
        }
    }

    /// Squared distance in (rapidity, φ) to another momentum (FastJet's `squared_distance`).
    pub fn squared_distance(&self, other: &PseudoJet) -> f64 {
        rap_phi_distance2(self.rap(), self.phi(), other.rap(), other.phi())
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.px.is_finite() && self.py.is_finite() && self.pz.is_finite() && self.e.is_finite()
    }
}

/// Squared (rapidity, φ) distance with φ wrapped, in FastJet's order of operations.
#[inline]
pub(crate) fn rap_phi_distance2(rap_a: f64, phi_a: f64, rap_b: f64, phi_b: f64) -> f64 {
    let mut dphi = (phi_a - phi_b).abs();
    if dphi > PI {
        dphi = TAU - dphi;
    }
    let drap = rap_a - rap_b;
    dphi * dphi + drap * drap
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinematics_follow_fastjet_conventions() {
        let p = PseudoJet::new(3.0, -4.0, 12.0, 13.5);
        assert_eq!(p.pt(), 5.0);
        assert!((p.phi() - (TAU + (-4.0f64).atan2(3.0))).abs() < 1e-15);
        assert!(p.phi() >= 0.0 && p.phi() < TAU);
        assert!(p.phi_std() < 0.0);
        let y = 0.5 * ((p.e + p.pz) / (p.e - p.pz)).ln();
        assert!((p.rap() - y).abs() < 1e-12);
        let eta = (p.pz / p.pt()).asinh();
        assert!((p.eta() - eta).abs() < 1e-12);
        assert!((p.m() - (13.5f64 * 13.5 - 169.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn beam_momenta_and_space_like_masses() {
        let beam = PseudoJet::new(0.0, 0.0, -7.0, 7.0);
        assert_eq!(beam.rap(), -(MAX_RAP + 7.0));
        assert_eq!(beam.phi(), 0.0);
        assert_eq!(beam.eta(), MAX_RAP);
        let tachyon = PseudoJet::new(3.0, 4.0, 0.0, 4.0);
        assert_eq!(tachyon.m(), -3.0);
        // The rapidity uses m² = 0 for a space-like momentum, so it stays finite.
        assert_eq!(tachyon.rap(), 0.5 * (25.0f64 / 16.0).ln());
    }

    #[test]
    fn distance_wraps_in_phi() {
        let a = PseudoJet::new(1.0, 1e-3, 0.0, 1.0);
        let b = PseudoJet::new(1.0, -1e-3, 0.0, 1.0);
        assert!(a.squared_distance(&b) < 1e-5);
    }
}
