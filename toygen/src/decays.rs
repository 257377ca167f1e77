//! Decays of the unstable hadrons left by hadronisation and the soft remnant: B and D hadrons
//! (see `heavy`) and K_S, each flying from the primary vertex before it decays.

use crate::constants::*;
use crate::event::{Event, Particle};
use crate::heavy;
use crate::kinematics::{FourVec, two_body_decay};
use crate::sampling::EventRng;

/// Reusable buffers of the decays, kept across events to avoid allocations.
#[derive(Debug, Default)]
pub struct Buffers {
    primaries: Vec<Particle>,
    decay: Vec<Particle>,
}

/// Replaces every B, D and K_S by its decay products; B and D hadrons are kept as truth.
pub fn decay_unstable(rng: &mut EventRng, ev: &mut Event, buffers: &mut Buffers) {
    std::mem::swap(&mut ev.particles, &mut buffers.primaries);
    ev.particles.clear();
    for particle in &buffers.primaries {
        if particle.pid == KSHORT_PID {
            decay_kshort(rng, particle, &mut ev.particles);
            continue;
        }
        let Some(flavour) = heavy::of_hadron(particle.pid) else {
            ev.particles.push(*particle);
            continue;
        };
        let truth = heavy::decay(
            rng,
            particle,
            flavour,
            &mut buffers.decay,
            &mut ev.particles,
        );
        if flavour.hadron_pid == heavy::B_HADRON.hadron_pid {
            ev.b_hadrons.push(truth);
        } else {
            ev.c_hadrons.push(truth);
        }
    }
}

/// A K_S flies (p / m) c tau Exp(1) and decays to pi+ pi- or to pi0 pi0, each pi0 -> gamma
/// gamma at once; all two-body and isotropic. Its pions are the displaced tracks of light
/// jets (V0s), as in the full simulation.
fn decay_kshort(rng: &mut EventRng, k: &Particle, out: &mut Vec<Particle>) {
    let length = CTAU_KSHORT * rng.exp1();
    let vertex = k.p.p3().map(|x| x / M_KSHORT * length);
    let mut push = |p: FourVec, pid: i32, charge: i32| {
        out.push(Particle::daughter(p, pid, charge, k, vertex));
    };
    if rng.chance(KSHORT_TO_CHARGED) {
        let [a, b] = two_body_decay(k.p, M_PION, M_PION, rng.isotropic());
        push(a, 211, 1);
        push(b, -211, -1);
    } else {
        for pi0 in two_body_decay(k.p, M_PI0, M_PI0, rng.isotropic()) {
            for photon in two_body_decay(pi0, 0.0, 0.0, rng.isotropic()) {
                push(photon, 22, 0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kshort_decays_conserve_momentum_and_fly_like_ctau() {
        let mut rng = EventRng::new(6, 0, 0);
        let k = Particle::prompt(
            FourVec::from_pt_y_phi_m(5.0, 0.3, 0.1, M_KSHORT),
            KSHORT_PID,
            0,
            2,
        );
        let (mut charged, mut flight, n) = (0, 0.0, 4000);
        for _ in 0..n {
            let mut out = Vec::new();
            decay_kshort(&mut rng, &k, &mut out);
            let s = out.iter().fold(FourVec::default(), |s, p| s + p.p);
            assert!((s.e - k.p.e).abs() < 1e-9 && (s.pz - k.p.pz).abs() < 1e-9);
            assert!(out.iter().all(|p| p.parton == 2));
            charged += usize::from(out.iter().any(|p| p.charge != 0));
            flight += out[0].displacement();
        }
        assert!((charged as f64 / n as f64 - KSHORT_TO_CHARGED).abs() < 0.03);
        let expected = k.p.p() / M_KSHORT * CTAU_KSHORT;
        assert!((flight / n as f64 / expected - 1.0).abs() < 0.05);
    }

    #[test]
    fn unstable_hadrons_are_replaced_and_b_hadrons_recorded() {
        let mut rng = EventRng::new(6, 0, 1);
        let mut ev = Event::default();
        let p = FourVec::from_pt_y_phi_m(50.0, 0.0, 0.0, M_B_HADRON);
        ev.particles
            .push(Particle::prompt(p, heavy::B_HADRON.hadron_pid, 0, 0));
        let p = FourVec::from_pt_y_phi_m(3.0, 0.0, 1.0, M_KSHORT);
        ev.particles.push(Particle::prompt(p, KSHORT_PID, 0, 1));
        ev.particles.push(Particle::prompt(
            FourVec::from_p_m([1.0, 0.0, 0.0], M_PION),
            211,
            1,
            -1,
        ));
        decay_unstable(&mut rng, &mut ev, &mut Buffers::default());
        assert_eq!(ev.b_hadrons.len(), 1);
        assert!(
            ev.particles
                .iter()
                .all(|p| p.pid != KSHORT_PID && heavy::of_hadron(p.pid).is_none())
        );
        assert!(ev.particles.len() >= 5);
    }
}
