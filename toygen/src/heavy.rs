//! Heavy-flavour hadrons: a b (c) quark hands most of its momentum to a B (D) hadron, which
//! flies beta gamma c tau before decaying into a few tracks, sometimes with a lepton.

use crate::constants::*;
use crate::event::{HeavyHadron, Particle};
use crate::kinematics::{FourVec, rescale_into};
use crate::sampling::EventRng;

/// What distinguishes B from D hadrons in the toy.
#[derive(Debug)]
pub struct Flavour {
    /// PDG id standing for every hadron of the flavour (B+ or D0): the placeholder in the
    /// particle list before the decay, and the `gen_part_origin` of its products.
    pub hadron_pid: i32,
    /// Hadron mass.
    pub mass: f64,
    /// Proper decay length (mm).
    pub ctau: f64,
    /// Energy fraction z ~ Beta(z_alpha, z_beta).
    pub z_alpha: u32,
    /// See `z_alpha`.
    pub z_beta: u32,
    /// Fewest charged decay products.
    pub min_charged: u32,
    /// Poisson mean of the charged products above the minimum.
    pub extra_charged_mean: f64,
    /// Most charged decay products.
    pub max_charged: u32,
    /// Poisson mean of the photons among the products.
    pub photon_mean: f64,
    /// Poisson mean of the neutral hadrons among the products.
    pub neutral_mean: f64,
    /// Semileptonic branching fraction per lepton flavour (e, mu).
    pub semileptonic: f64,
}

/// B hadrons.
pub static B_HADRON: Flavour = Flavour {
    hadron_pid: 521,
    mass: M_B_HADRON,
    ctau: CTAU_B,
    z_alpha: Z_B_ALPHA,
    z_beta: Z_B_BETA,
    min_charged: B_MIN_CHARGED,
    extra_charged_mean: B_EXTRA_CHARGED_MEAN,
    max_charged: B_MAX_CHARGED,
    photon_mean: B_PHOTON_MEAN,
    neutral_mean: B_NEUTRAL_MEAN,
    semileptonic: B_SEMILEPTONIC,
};

/// D hadrons from c quarks.
pub static C_HADRON: Flavour = Flavour {
    hadron_pid: 421,
    mass: M_C_HADRON,
    ctau: CTAU_C,
    z_alpha: Z_C_ALPHA,
    z_beta: Z_C_BETA,
    min_charged: C_MIN_CHARGED,
    extra_charged_mean: C_EXTRA_CHARGED_MEAN,
    max_charged: C_MAX_CHARGED,
    photon_mean: C_PHOTON_MEAN,
    neutral_mean: C_NEUTRAL_MEAN,
    semileptonic: C_SEMILEPTONIC,
};

/// The heavy flavour a quark of this PDG id hadronises into, if any.
pub fn of_quark(pdg: i32) -> Option<&'static Flavour> {
    match pdg.abs() {
        5 => Some(&B_HADRON),
        4 => Some(&C_HADRON),
        _ => None,
    }
}

/// The heavy flavour of an undecayed placeholder hadron, if it is one.
pub fn of_hadron(pid: i32) -> Option<&'static Flavour> {
    [&B_HADRON, &C_HADRON]
        .into_iter()
        .find(|f| f.hadron_pid == pid)
}

/// PDG ids of the neutrinos, which leave the event unseen.
fn is_neutrino(pid: i32) -> bool {
    matches!(pid.abs(), 12 | 14)
}

/// Decays `hadron` and appends its visible products to `out`; returns the hadron's truth.
///
/// Products are drawn in the rest frame (one kaon, pions, maybe a lepton and its neutrino,
/// photons, neutral hadrons) with exponential momenta and random directions, then rescaled
/// into the hadron's four-momentum, so the decay conserves it exactly. All share the decay
/// vertex at beta gamma c tau times an exponential along the flight direction.
pub fn decay(
    rng: &mut EventRng,
    hadron: &Particle,
    flavour: &Flavour,
    scratch: &mut Vec<Particle>,
    out: &mut Vec<Particle>,
) -> HeavyHadron {
    let flight_dir = hadron.p.p3().map(|x| x / flavour.mass);
    let length = flavour.ctau * rng.exp1();
    let vertex = flight_dir.map(|x| x * length);
    let flight = vertex.iter().map(|x| x * x).sum::<f64>().sqrt();

    scratch.clear();
    let mut push = |rng: &mut EventRng, pid: i32, charge: i32, m: f64| {
        let magnitude = DECAY_P_MEAN * rng.exp1();
        let p = rng.isotropic().map(|x| x * magnitude);
        scratch.push(Particle::daughter(
            FourVec::from_p_m(p, m),
            pid,
            charge,
            hadron,
            vertex,
        ));
    };
    let n_charged =
        (flavour.min_charged + rng.poisson(flavour.extra_charged_mean)).min(flavour.max_charged);
    let first_sign = if rng.chance(0.5) { 1 } else { -1 };
    let lepton = rng.uniform();
    let mut has_lepton = false;
    for k in 0..n_charged {
        // Alternating charges keep the decay roughly neutral.
        let q = if k % 2 == 0 { first_sign } else { -first_sign };
        if k == 0 {
            push(rng, 321 * q, q, M_KAON);
        } else if k == 1 && lepton < 2.0 * flavour.semileptonic {
            let (pid, m) = if lepton < flavour.semileptonic {
                (11, M_ELECTRON)
            } else {
                (13, M_MUON)
            };
            // A negative lepton has a positive PDG id.
            push(rng, -pid * q, q, m);
            has_lepton = true;
        } else {
            push(rng, 211 * q, q, M_PION);
        }
    }
    if has_lepton {
        // The neutrino takes its share of the momentum and is then dropped.
        push(rng, 12, 0, 0.0);
    }
    for _ in 0..rng.poisson(flavour.photon_mean) {
        push(rng, 22, 0, 0.0);
    }
    for _ in 0..rng.poisson(flavour.neutral_mean) {
        push(rng, 130, 0, M_KLONG);
    }
    // Too heavy a set (rare: a D with many products) sheds its last products.
    while !scratch.is_empty() && !rescale_into(scratch, hadron.p) {
        scratch.pop();
    }
    out.extend(scratch.iter().filter(|p| !is_neutrino(p.pid)));

    HeavyHadron {
        p: hadron.p,
        parton: hadron.parton,
        flight,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_conserves_momentum_up_to_the_neutrino_and_flies_like_ctau() {
        let mut rng = EventRng::new(11, 0, 0);
        let (mut scratch, mut out) = (Vec::new(), Vec::new());
        let p = FourVec::from_pt_y_phi_m(40.0, 0.5, 1.0, M_B_HADRON);
        let hadron = Particle::prompt(p, B_HADRON.hadron_pid, 0, 3);
        let n = 4000;
        let mut sum_flight = 0.0;
        let mut charged = 0;
        for _ in 0..n {
            out.clear();
            let truth = decay(&mut rng, &hadron, &B_HADRON, &mut scratch, &mut out);
            sum_flight += truth.flight;
            let visible = out.iter().fold(FourVec::default(), |s, q| s + q.p);
            if out.iter().all(|q| q.pid.abs() != 11 && q.pid.abs() != 13) {
                assert!((visible.e - p.e).abs() < 1e-6 * p.e);
            } else {
                assert!(visible.e <= p.e + 1e-6);
            }
            assert!(
                out.iter()
                    .all(|q| q.parton == 3 && q.vertex == out[0].vertex)
            );
            charged += out.iter().filter(|q| q.charge != 0).count();
        }
        // Mean flight = p / m * c tau.
        let expected = p.p() / M_B_HADRON * CTAU_B;
        assert!((sum_flight / n as f64 / expected - 1.0).abs() < 0.05);
        let mean_charged = charged as f64 / n as f64;
        assert!((4.5..6.0).contains(&mean_charged), "{mean_charged}");
    }
}
