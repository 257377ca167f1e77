//! Hadronisation: each parton becomes a collimated spray of hadrons and photons that carries
//! its three-momentum exactly; the sprays of a resonance's partons are then rescaled into the
//! resonance's four-momentum.

use crate::constants::*;
use crate::event::{Event, Particle};
use crate::hard::GLUON;
use crate::heavy;
use crate::kinematics::{FourVec, rescale_into};
use crate::sampling::EventRng;

/// Mean number of fragmentation hadrons of a parton of energy e (GeV).
fn mean_multiplicity(e: f64, gluon: bool) -> f64 {
    let quark = MULT_A * e.max(0.0).powf(MULT_POWER);
    if gluon {
        quark * MULT_GLUON_FACTOR
    } else {
        quark
    }
}

/// A hadron or photon species drawn from the fragmentation mix: (PDG id, charge, mass).
pub fn species(rng: &mut EventRng) -> (i32, i32, f64) {
    let u = rng.uniform();
    let sign = if rng.chance(0.5) { 1 } else { -1 };
    if u < FRAC_PION {
        (211 * sign, sign, M_PION)
    } else if u < FRAC_PION + FRAC_KAON {
        (321 * sign, sign, M_KAON)
    } else if u < FRAC_PION + FRAC_KAON + FRAC_PROTON {
        (2212 * sign, sign, M_PROTON)
    } else if u < FRAC_PION + FRAC_KAON + FRAC_PROTON + FRAC_PHOTON {
        (22, 0, 0.0)
    } else if u < FRAC_PION + FRAC_KAON + FRAC_PROTON + FRAC_PHOTON + FRAC_KSHORT {
        (KSHORT_PID, 0, M_KSHORT)
    } else {
        (130, 0, M_KLONG)
    }
}

/// Two unit vectors completing `axis` (a unit vector) to an orthonormal basis.
fn transverse_basis(axis: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    // Cross with a coordinate axis well away from `axis`, so the product never vanishes.
    let helper = if axis[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let e1 = cross(axis, helper);
    let n = e1.iter().map(|x| x * x).sum::<f64>().sqrt();
    let e1 = e1.map(|x| x / n);
    (e1, cross(axis, e1))
}

/// Fragments parton `index` into the event's particles.
///
/// A heavy quark first hands a Beta-distributed fraction z of its momentum to a B / D hadron
/// (a placeholder particle that decays later). The rest is shared among a Poisson number of
/// hadrons (mean growing as E^0.42): longitudinal fractions from squared exponentials (a few
/// leading particles, many soft ones), Gaussian kT around the axis (as in the Lund model).
/// The kT are balanced, so the spray's three-momentum equals the parton's; its energy exceeds
/// the parton's by the spray's mass, as a jet's does.
fn fragment(rng: &mut EventRng, ev: &mut Event, index: usize) {
    let parton = ev.partons[index];
    let p = parton.p.p();
    if p <= 0.0 {
        return;
    }
    let axis = parton.p.p3().map(|x| x / p);
    let (e1, e2) = transverse_basis(axis);
    let start = ev.particles.len();

    let flavour = heavy::of_quark(parton.pdg);
    let z_drawn = flavour.map_or(0.0, |f| rng.beta_int(f.z_alpha, f.z_beta));
    let gluon = parton.pdg == GLUON;
    let n_light = rng.poisson(mean_multiplicity((1.0 - z_drawn) * parton.p.e, gluon));
    // A light parton makes at least one hadron; a heavy one without light companions hands
    // everything to its hadron.
    let n_light = if flavour.is_none() {
        n_light.max(1)
    } else {
        n_light
    };
    let z_heavy = if n_light == 0 { 1.0 } else { z_drawn };

    // First pass: the particles hold (longitudinal weight, kx, ky, mass) for now.
    let mut weight_sum = 0.0;
    let (mut kx_sum, mut ky_sum) = (0.0, 0.0);
    let mut push = |rng: &mut EventRng, pid: i32, charge: i32, m: f64, w: f64| {
        let (kx, ky) = (KT_SIGMA * rng.normal(), KT_SIGMA * rng.normal());
        kx_sum += kx;
        ky_sum += ky;
        weight_sum += w;
        let raw = FourVec::new(w, kx, ky, m);
        ev.particles
            .push(Particle::prompt(raw, pid, charge, index as i32));
    };
    if let Some(f) = flavour {
        push(rng, f.hadron_pid, 0, f.mass, 0.0);
    }
    for _ in 0..n_light {
        let (pid, charge, m) = species(rng);
        let w = rng.exp1();
        push(rng, pid, charge, m, w * w);
    }

    // Second pass: weights become momenta along the axis, kT are balanced, masses on shell.
    let n = (ev.particles.len() - start) as f64;
    let (kx_mean, ky_mean) = (kx_sum / n, ky_sum / n);
    let heavy_index = flavour.map(|_| start);
    for (i, particle) in ev.particles.iter_mut().enumerate().skip(start) {
        let raw = particle.p;
        let p_long = if heavy_index == Some(i) {
            z_heavy * p
        } else {
            (1.0 - z_heavy) * p * raw.px / weight_sum
        };
        let (kx, ky) = (raw.py - kx_mean, raw.pz - ky_mean);
        let p3 = [0, 1, 2].map(|k| p_long * axis[k] + kx * e1[k] + ky * e2[k]);
        particle.p = FourVec::from_p_m(p3, raw.e);
    }
}

/// Hadronises every parton of the event and keeps each resonance's four-momentum. The
/// unstable hadrons (B, D, K_S) are left for `decays::decay_unstable`.
pub fn hadronize(rng: &mut EventRng, ev: &mut Event) {
    let mut group_start = 0;
    for i in 0..ev.partons.len() {
        let mother = ev.partons[i].mother;
        if i == 0 || ev.partons[i - 1].mother != mother {
            group_start = ev.particles.len();
        }
        fragment(rng, ev, i);
        let group_ends = ev
            .partons
            .get(i + 1)
            .is_none_or(|next| next.mother != mother);
        if group_ends && mother >= 0 {
            // A colour-singlet resonance decay: its hadrons carry its four-momentum exactly.
            let target = ev.resonances[mother as usize];
            rescale_into(&mut ev.particles[group_start..], target);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decays::{Buffers, decay_unstable};
    use crate::hard::{self, B_QUARK};
    use crate::process::Process;

    fn spray(rng: &mut EventRng, p: FourVec, pdg: i32) -> Event {
        // (K_S stay undecayed here, so they count as one particle each.)
        let mut ev = Event::default();
        ev.add_parton(p, pdg, -1);
        fragment(rng, &mut ev, 0);
        ev
    }

    fn sum(ps: &[Particle]) -> FourVec {
        ps.iter().fold(FourVec::default(), |s, p| s + p.p)
    }

    #[test]
    fn a_spray_carries_its_partons_momentum_and_is_collimated() {
        let mut rng = EventRng::new(1, 0, 0);
        for pdg in [GLUON, 2, B_QUARK] {
            let parton = FourVec::from_pt_y_phi_m(100.0, 0.8, -2.0, hard::parton_mass(pdg));
            let ev = spray(&mut rng, parton, pdg);
            let s = sum(&ev.particles);
            for (a, b) in s.p3().iter().zip(parton.p3()) {
                assert!((a - b).abs() < 1e-9 * parton.p());
            }
            // The whole spray (wide-angle soft hadrons included) has a mass of a third of its
            // energy or so: not zero, not a second resonance.
            assert!(s.m() > 5.0 && s.m() < 0.5 * parton.e, "{pdg}: {}", s.m());
            assert!(ev.particles.iter().all(|p| p.parton == 0));
        }
    }

    #[test]
    fn multiplicity_grows_with_energy_and_is_larger_for_gluons() {
        let mut rng = EventRng::new(2, 0, 0);
        let mean_n = |rng: &mut EventRng, pt: f64, pdg: i32| {
            let p = FourVec::from_pt_y_phi_m(pt, 0.0, 0.0, 0.0);
            (0..400)
                .map(|_| spray(rng, p, pdg).particles.len())
                .sum::<usize>() as f64
                / 400.0
        };
        let (q30, q300, g300) = (
            mean_n(&mut rng, 30.0, 1),
            mean_n(&mut rng, 300.0, 1),
            mean_n(&mut rng, 300.0, GLUON),
        );
        assert!(q300 > 2.0 * q30, "{q30} {q300}");
        assert!(g300 > 1.2 * q300, "{q300} {g300}");
    }

    #[test]
    fn a_b_quark_makes_one_b_hadron_with_most_of_its_momentum() {
        let mut rng = EventRng::new(3, 0, 0);
        let parton = FourVec::from_pt_y_phi_m(60.0, 0.0, 0.0, M_B_QUARK);
        let mut z_sum = 0.0;
        for _ in 0..500 {
            let ev = spray(&mut rng, parton, B_QUARK);
            let heavy: Vec<_> = ev
                .particles
                .iter()
                .filter(|p| heavy::of_hadron(p.pid).is_some())
                .collect();
            assert_eq!(heavy.len(), 1);
            z_sum += heavy[0].p.p() / parton.p();
        }
        assert!((z_sum / 500.0 - 0.73).abs() < 0.03);
    }

    #[test]
    fn resonance_daughters_keep_its_four_momentum_through_hadronisation() {
        let mut buffers = Buffers::default();
        for n in 0..50 {
            let mut rng = EventRng::new(4, 2, n);
            let mut ev = Event::default();
            hard::generate(Process::Zz4b, &mut rng, &mut ev);
            hadronize(&mut rng, &mut ev);
            decay_unstable(&mut rng, &mut ev, &mut buffers);
            assert!(ev.b_hadrons.len() >= 4);
            for (r, boson) in ev.resonances.iter().enumerate() {
                let ours: Vec<Particle> = ev
                    .particles
                    .iter()
                    .filter(|p| p.parton >= 0 && ev.partons[p.parton as usize].mother == r as i32)
                    .copied()
                    .collect();
                // Exact unless a neutrino of a semileptonic decay took its share.
                if ours.iter().any(|p| matches!(p.pid.abs(), 11 | 13)) {
                    continue;
                }
                let s = sum(&ours);
                assert!((s.e - boson.e).abs() < 1e-6 * boson.e && (s.m() - boson.m()).abs() < 1e-4);
            }
        }
    }
}
