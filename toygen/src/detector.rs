//! A Delphes-like detector: acceptance, the calorimeters taking over beyond the tracker,
//! per-particle energy smearing, and measured impact parameters with pT-dependent errors.

use crate::constants::*;
use crate::event::Particle;
use crate::kinematics::FourVec;
use crate::sampling::EventRng;

/// Quadrature sum.
fn quad(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

/// Relative resolution of a calorimeter with constant and stochastic terms, at energy e.
fn calo_resolution(constant: f64, stochastic: f64, e: f64) -> f64 {
    quad(constant, stochastic / e.max(1e-3).sqrt())
}

/// A log-normal factor of mean 1 and relative width `sigma` (never negative, as in Delphes).
fn smearing_factor(rng: &mut EventRng, sigma: f64) -> f64 {
    let s2 = (1.0 + sigma * sigma).ln();
    (s2.sqrt() * rng.normal() - 0.5 * s2).exp()
}

/// Transverse and longitudinal impact-parameter resolutions (mm) of a track of transverse
/// momentum pt and cosh(eta) = |p| / pT: a constant term and a multiple-scattering term
/// growing as 1/pT and with |eta|.
pub fn impact_resolution(pt: f64, cosh: f64) -> (f64, f64) {
    let pt = pt.max(1e-3);
    (
        quad(D0_RES_CONST, D0_RES_MS * cosh.sqrt() / pt),
        quad(DZ_RES_CONST, DZ_RES_MS * cosh * cosh.sqrt() / pt),
    )
}

/// The detector's |eta| boundaries as cosh(eta) = |p| / pT, which particles give without a
/// logarithm.
struct Boundaries {
    acceptance: f64,
    tracker: f64,
    forward: f64,
}

impl Boundaries {
    fn new() -> Self {
        Boundaries {
            acceptance: ETA_MAX.cosh(),
            tracker: TRACKER_ETA_MAX.cosh(),
            forward: HF_ETA_MIN.cosh(),
        }
    }
}

/// Measures every particle in place and drops those the detector does not see.
pub fn reconstruct(rng: &mut EventRng, particles: &mut Vec<Particle>) {
    let bounds = Boundaries::new();
    particles.retain_mut(|p| measure(rng, &bounds, p));
}

/// Whether a production vertex lies inside the tracker volume.
fn inside_tracker(v: [f64; 3]) -> bool {
    v[0] * v[0] + v[1] * v[1] < TRACKER_RADIUS * TRACKER_RADIUS && v[2].abs() < TRACKER_HALF_LENGTH
}

/// Measures one particle; false when it is lost (outside |eta| < 5, muons without a track).
fn measure(rng: &mut EventRng, bounds: &Boundaries, particle: &mut Particle) -> bool {
    let pt = particle.p.pt();
    if pt <= 0.0 {
        return false;
    }
    let cosh = particle.p.p() / pt;
    if cosh > bounds.acceptance {
        return false;
    }
    if particle.charge != 0 && (cosh > bounds.tracker || !inside_tracker(particle.vertex)) {
        // No track: an electron showers like a photon, a hadron like a neutral hadron, and a
        // muon leaves almost nothing.
        match particle.pid.abs() {
            13 => return false,
            11 => particle.pid = 22,
            _ => particle.pid = 130,
        }
        particle.charge = 0;
    }
    if particle.charge != 0 {
        measure_track(rng, particle, cosh);
    } else {
        measure_deposit(rng, particle, cosh > bounds.forward);
    }
    true
}

/// A track: smeared momentum (mass kept) and impact parameters from its production vertex.
fn measure_track(rng: &mut EventRng, particle: &mut Particle, cosh: f64) {
    let p = particle.p;
    let pt = p.pt();
    // At a per-cent resolution a Gaussian factor cannot go negative; no log-normal needed.
    let f = 1.0 + quad(TRACK_RES_CONST, TRACK_RES_PT * pt) * rng.normal();
    particle.p = FourVec::from_p_m(p.p3().map(|x| x * f), p.m());

    // Straight-line extrapolation to the point of closest approach to the beam line, with
    // Delphes's sign convention.
    let [x, y, z] = particle.vertex;
    let d0 = (x * p.py - y * p.px) / pt;
    let dz = z - (x * p.px + y * p.py) / pt * (p.pz / pt);
    let (d0err, dzerr) = impact_resolution(pt, cosh);
    particle.d0 = d0 + d0err * rng.normal();
    particle.dz = dz + dzerr * rng.normal();
    particle.d0err = d0err;
    particle.dzerr = dzerr;
}

/// A calorimeter deposit: smeared energy, massless along the particle's direction (as Delphes
/// towers), impact parameters 0.
fn measure_deposit(rng: &mut EventRng, particle: &mut Particle, forward: bool) {
    let p = particle.p;
    let (constant, stochastic) = if forward {
        (HF_RES_CONST, HF_RES_STOCH)
    } else if particle.pid == 22 {
        (ECAL_RES_CONST, ECAL_RES_STOCH)
    } else {
        (HCAL_RES_CONST, HCAL_RES_STOCH)
    };
    let e = p.e * smearing_factor(rng, calo_resolution(constant, stochastic, p.e));
    let scale = e / p.p();
    particle.p = FourVec::new(p.px * scale, p.py * scale, p.pz * scale, e);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smearing_keeps_the_mean_and_has_the_resolution() {
        let mut rng = EventRng::new(5, 0, 0);
        let n = 20000;
        let sigma = 0.3;
        let xs: Vec<f64> = (0..n).map(|_| smearing_factor(&mut rng, sigma)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 1.0).abs() < 0.01 && (var.sqrt() - sigma).abs() < 0.01);
        assert!(xs.iter().all(|x| *x > 0.0));
    }

    #[test]
    fn impact_resolution_falls_with_pt_and_grows_with_eta() {
        let (a, _) = impact_resolution(1.0, 1.0);
        let (b, _) = impact_resolution(20.0, 1.0);
        let (_, c) = impact_resolution(1.0, 2.4f64.cosh());
        let (_, d) = impact_resolution(1.0, 1.0);
        assert!(a > 4.0 * b && b > D0_RES_CONST && c > 5.0 * d);
    }

    #[test]
    fn charged_beyond_the_tracker_become_neutral_deposits() {
        let mut rng = EventRng::new(5, 0, 1);
        let forward = FourVec::from_pt_y_phi_m(5.0, 3.5, 0.0, M_PION);
        let central = FourVec::from_pt_y_phi_m(5.0, 0.5, 0.0, M_PION);
        let mut ps = vec![
            Particle::prompt(forward, 211, 1, 0),
            Particle::prompt(forward, 13, -1, 0),
            Particle::prompt(central, 211, 1, 0),
        ];
        reconstruct(&mut rng, &mut ps);
        assert_eq!(ps.len(), 2);
        assert_eq!((ps[0].pid, ps[0].charge, ps[0].d0err), (130, 0, 0.0));
        assert_eq!(ps[1].charge, 1);
        assert!(ps[1].d0err > 0.0 && ps[1].dzerr > 0.0);
    }
}
