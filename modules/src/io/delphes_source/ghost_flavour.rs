//! `jet_hadronFlavor` and `jet_partonFlavor`: the ghost-matched flavours of the stored jets,
//! as the paper's ntupler finds them (`shared/reference/NTUPLER.md` §5; its
//! `JetGhostMatching.h`). The particle-flow constituents of all the collection's jets, with
//! generator particles added as ghosts (their momenta times 10⁻¹⁸), are clustered again with
//! anti-kt R = 0.4; each stored jet takes the nearest new jet within ΔR < 0.2 and the ghosts
//! in it:
//! - ghosts: the last B and C hadrons of their decay chains, the status-23 electrons, muons
//!   and hadronically decaying taus, the status-23 quarks and gluons (all with PT > 0);
//! - hadron flavour: 5 with a B hadron, else 4 with a C hadron, else 0 (also unmatched);
//! - parton flavour: from the matched leptons and partons by decreasing PT, a code of
//!   [`parton_flavour`] (−1 when unmatched or when nothing applies).

use super::ntupler::{GenRecord, P4};
use crate::btag::features::wrap_phi;
use hh4b_jets::{Algorithm, ClusterSequence, JetDefinition, JetError, PseudoJet};

/// The radius of the re-clustering (the ntupler's `jetR`, for its AK4 jets).
const RADIUS: f64 = 0.4;
/// How much smaller a ghost's momentum is than its generator particle's.
const GHOST_SCALE: f64 = 1e-18;
/// A stored jet matches a re-clustered one closer than this in (eta, phi).
const MATCH_RADIUS: f64 = 0.2;
/// Pythia's status of the outgoing particles of the hardest process.
const HARD_OUTGOING: i32 = 23;
/// The ntupler's hadron flavours.
const HADRON_B: i32 = 5;
const HADRON_C: i32 = 4;
const HADRON_LIGHT: i32 = 0;
/// The parton flavour of an unmatched jet, or of one whose ghosts fit no label.
const PARTON_INVALID: i32 = -1;

/// What a ghost stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ghost {
    BHadron,
    CHadron,
    /// An electron, a muon or a hadronic tau (status 23).
    Lepton,
    /// A quark or a gluon (status 23).
    Parton,
}

/// A jet's axis and its particle-flow constituents (their 4-vectors, in the order the jet
/// lists them; without those of no momentum and no direction, [`P4::is_null`]).
pub(super) struct StoredJet {
    pub(super) eta: f64,
    pub(super) phi: f64,
    pub(super) constituents: Vec<P4>,
}

/// The (hadron, parton) flavour of each of `jets`, in order, with `record`'s ghosts; an error
/// names what is not finite.
pub(super) fn ghost_flavours(
    jets: &[StoredJet],
    record: &GenRecord,
) -> Result<Vec<(i32, i32)>, String> {
    let ghosts = ghosts(record);
    let mut inputs: Vec<PseudoJet> = jets
        .iter()
        .flat_map(|j| &j.constituents)
        .map(|p| PseudoJet::new(p.px, p.py, p.pz, p.e))
        .collect();
    let n_particles = inputs.len();
    inputs.extend(ghosts.iter().map(|&(_, i)| {
        let v = |k: usize| f64::from(record.f32[k][i]) * GHOST_SCALE;
        PseudoJet::new(v(0), v(1), v(2), v(3))
    }));
    if inputs.is_empty() {
        return Ok(vec![(HADRON_LIGHT, PARTON_INVALID); jets.len()]);
    }
    let definition = JetDefinition::new(Algorithm::AntiKt, RADIUS).map_err(|e| e.to_string())?;
    let sequence = ClusterSequence::new(&inputs, &definition).map_err(|e| match e {
        JetError::NonFinite { index, .. } => non_finite(jets, &ghosts, index),
        e => e.to_string(),
    })?;
    let reclustered = sequence.inclusive_jets(0.0);
    Ok(jets
        .iter()
        .map(|jet| match nearest(&sequence, &reclustered, jet) {
            None => (HADRON_LIGHT, PARTON_INVALID),
            Some(id) => {
                let matched: Vec<(Ghost, usize)> = sequence
                    .constituents(id)
                    .into_iter()
                    .filter_map(|k| k.checked_sub(n_particles))
                    .map(|g| ghosts[g])
                    .collect();
                (hadron_flavour(&matched), flavour_of(&matched, record))
            }
        })
        .collect())
}

/// What input `index` of the re-clustering is, for an error: a jet's constituent or a ghost.
fn non_finite(jets: &[StoredJet], ghosts: &[(Ghost, usize)], mut index: usize) -> String {
    for (j, jet) in jets.iter().enumerate() {
        match index.checked_sub(jet.constituents.len()) {
            None => {
                return format!(
                    "particle-flow constituent {index} of jet {j} has a non-finite momentum"
                );
            }
            Some(rest) => index = rest,
        }
    }
    match ghosts.get(index) {
        Some(&(_, i)) => format!("generator particle {i} (a ghost) has a non-finite momentum"),
        None => "a non-finite momentum".into(),
    }
}

/// The re-clustered jet nearest `jet` within [`MATCH_RADIUS`] (the first of equals).
fn nearest(sequence: &ClusterSequence, reclustered: &[usize], jet: &StoredJet) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for &id in reclustered {
        let p = sequence.jet(id);
        let dr = delta_r(jet.eta, jet.phi, p.eta(), p.phi());
        if dr < MATCH_RADIUS && best.is_none_or(|(_, b)| dr < b) {
            best = Some((id, dr));
        }
    }
    best.map(|(id, _)| id)
}

/// ΔR with Δφ folded into one turn (as ROOT's `TVector2::Phi_mpi_pi`, up to the sign at ±π).
fn delta_r(eta1: f64, phi1: f64, eta2: f64, phi2: f64) -> f64 {
    (eta1 - eta2).hypot(wrap_phi(phi1 - phi2))
}

/// The event's ghosts with their record indices: leptons, B hadrons, C hadrons, partons (the
/// ntupler's order), each in record order.
fn ghosts(record: &GenRecord) -> Vec<(Ghost, usize)> {
    // As the ntupler's `PT <= 0` skip, which lets a NaN through (to the non-finite error).
    let with_pt = || (0..record.len()).filter(|&i| !(record.f32[4][i] <= 0.0));
    let hard = |i: &usize| record.status[*i] == HARD_OUTGOING;
    let is_lepton = |i: &usize| match record.pid[*i].unsigned_abs() {
        11 | 13 => true,
        15 => is_hadronic_tau(record, *i),
        _ => false,
    };
    let is_parton = |i: &usize| matches!(record.pid[*i].unsigned_abs(), 1..=6 | 21);
    let last_of = |has: fn(i32) -> bool| {
        move |i: &usize| {
            has(record.pid[*i]) && !record.daughter_range(*i).any(|d| has(record.pid[d]))
        }
    };
    let tagged = |kind: Ghost| move |i: usize| (kind, i);
    with_pt()
        .filter(hard)
        .filter(is_lepton)
        .map(tagged(Ghost::Lepton))
        .chain(
            with_pt()
                .filter(last_of(has_bottom))
                .map(tagged(Ghost::BHadron)),
        )
        .chain(
            with_pt()
                .filter(last_of(has_charm))
                .map(tagged(Ghost::CHadron)),
        )
        .chain(
            with_pt()
                .filter(hard)
                .filter(is_parton)
                .map(tagged(Ghost::Parton)),
        )
        .collect()
}

/// The hundreds or thousands digit of |PID| is 5 (the ntupler's `hasBottom`).
fn has_bottom(pid: i32) -> bool {
    heavy_digit(pid, 5)
}

/// The hundreds or thousands digit of |PID| is 4 (the ntupler's `hasCharm`).
fn has_charm(pid: i32) -> bool {
    heavy_digit(pid, 4)
}

fn heavy_digit(pid: i32, quark: u32) -> bool {
    let a = pid.unsigned_abs();
    (a / 100) % 10 == quark || (a / 1000) % 10 == quark
}

/// A tau whose last copy (following daughters of its own PID) has no electron or muon among
/// its daughters.
fn is_hadronic_tau(record: &GenRecord, tau: usize) -> bool {
    let last = last_copy(record, tau);
    !record
        .daughter_range(last)
        .any(|d| matches!(record.pid[d].unsigned_abs(), 11 | 13))
}

/// The ntupler's `getFinalState`: down the first daughter with the particle's PID, as long as
/// there is one (at most as many steps as the record has particles, against a loop).
fn last_copy(record: &GenRecord, start: usize) -> usize {
    let mut here = start;
    for _ in 0..record.len() {
        let next = record
            .daughter_range(here)
            .find(|&d| record.pid[d] == record.pid[start]);
        match next {
            Some(d) if record.d1[here] >= 0 => here = d,
            _ => break,
        }
    }
    here
}

fn hadron_flavour(matched: &[(Ghost, usize)]) -> i32 {
    let has = |kind| matched.iter().any(|&(k, _)| k == kind);
    match (has(Ghost::BHadron), has(Ghost::CHadron)) {
        (true, _) => HADRON_B,
        (false, true) => HADRON_C,
        _ => HADRON_LIGHT,
    }
}

/// The parton flavour of a jet's matched ghosts: its leptons, then its partons, by decreasing
/// PT (a stable sort over record order; the ntupler's over FastJet's constituent order, so the
/// two can differ only for exactly equal PT).
fn flavour_of(matched: &[(Ghost, usize)], record: &GenRecord) -> i32 {
    let mut pids: Vec<(f32, i32)> = [Ghost::Lepton, Ghost::Parton]
        .iter()
        .flat_map(|&kind| matched.iter().filter(move |&&(k, _)| k == kind))
        .map(|&(_, i)| (record.f32[4][i], record.pid[i]))
        .collect();
    pids.sort_by(|a, b| b.0.total_cmp(&a.0));
    let pids: Vec<i32> = pids.into_iter().map(|(_, pid)| pid).collect();
    parton_flavour(&pids)
}

/// The ntupler's `partonFlavor` of the PIDs of a jet's matched leptons and partons, by
/// decreasing PT: an opposite-sign pair of the same kind leading gives its pair code, else the
/// leader its own, else −1 (also for a top or no particle). Codes, the index of the
/// ntupler's labels: b 0, b̄ 1, c 2, c̄ 3, s 4, s̄ 5, d 6, d̄ 7, u 8, ū 9, g 10, e⁻ 11, e⁺ 12,
/// μ⁻ 13, μ⁺ 14, τ⁻ 15, τ⁺ 16, bb̄ 17, cc̄ 18, ss̄ 19, dd̄ 20, uū 21, gg 22, e⁺e⁻ 23, μ⁺μ⁻ 24,
/// τ⁺τ⁻ 25.
pub(super) fn parton_flavour(pids: &[i32]) -> i32 {
    if let [a, b, ..] = *pids {
        let opposite = (a < 0) != (b < 0);
        let pair = match a.unsigned_abs() {
            _ if a == 21 && b == 21 => Some(22),
            _ if a.unsigned_abs() != b.unsigned_abs() || !opposite => None,
            11 => Some(23),
            13 => Some(24),
            15 => Some(25),
            5 => Some(17),
            4 => Some(18),
            3 => Some(19),
            1 => Some(20),
            2 => Some(21),
            _ => None,
        };
        if let Some(code) = pair {
            return code;
        }
    }
    let Some(&leader) = pids.first() else {
        return PARTON_INVALID;
    };
    let negative = i32::from(leader < 0);
    match leader.unsigned_abs() {
        11 => 11 + negative,
        13 => 13 + negative,
        15 => 15 + negative,
        _ if leader == 21 => 10,
        5 => negative,
        4 => 2 + negative,
        3 => 4 + negative,
        1 => 6 + negative,
        2 => 8 + negative,
        _ => PARTON_INVALID,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A generator particle: PID, status, D1, D2, PT, eta, phi (massless).
    type Particle = (i32, i32, i32, i32, f32, f32, f32);

    /// The record's columns, owned; [`Columns::record`] views them.
    struct Columns {
        i32s: [Vec<i32>; 7],
        f32s: [Vec<f32>; 8],
    }

    impl Columns {
        fn of(particles: &[Particle]) -> Self {
            let mut c = Columns {
                i32s: Default::default(),
                f32s: Default::default(),
            };
            for &(pid, status, d1, d2, pt, eta, phi) in particles {
                let p = P4::from_pt_eta_phi_m(pt.into(), eta.into(), phi.into(), 0.0);
                for (col, v) in c.i32s.iter_mut().zip([pid, status, -1, -1, d1, d2, 0]) {
                    col.push(v);
                }
                let values = [p.px, p.py, p.pz, p.e].map(|v| v as f32);
                for (col, v) in c
                    .f32s
                    .iter_mut()
                    .zip(values.into_iter().chain([pt, eta, phi, 0.0]))
                {
                    col.push(v);
                }
            }
            c
        }

        fn record(&self) -> GenRecord<'_> {
            GenRecord::from_columns(
                self.i32s.each_ref().map(Vec::as_slice),
                self.f32s.each_ref().map(Vec::as_slice),
            )
        }
    }

    /// A stored jet at (eta, phi) of three particles around it, 60 GeV in all.
    fn jet(eta: f64, phi: f64) -> StoredJet {
        let particle = |de: f64, dp: f64, pt| P4::from_pt_eta_phi_m(pt, eta + de, phi + dp, 0.0);
        StoredJet {
            eta,
            phi,
            constituents: vec![
                particle(0.0, 0.0, 40.0),
                particle(0.1, 0.0, 10.0),
                particle(-0.1, 0.05, 10.0),
            ],
        }
    }

    #[test]
    fn each_jet_takes_the_ghosts_clustered_with_its_particles() {
        let columns = Columns::of(&[
            (5, 23, -1, -1, 80.0, 0.02, 0.51),   // b quark, in jet A
            (521, 2, -1, -1, 50.0, 0.05, 0.48),  // B+, in jet A
            (21, 23, -1, -1, 70.0, 1.03, -0.5),  // gluon, in jet B
            (421, 2, -1, -1, 20.0, 0.97, -0.52), // D0, in jet B
            (511, 2, 5, 5, 30.0, 0.95, -0.45),   // B0 oscillating into the B0bar after it:
            (-511, 2, -1, -1, 0.0, 0.95, -0.45), // only the last of a chain counts, and
            (5, 71, -1, -1, 30.0, -1.0, 2.0),    // PT > 0; a b of status 71 is no ghost
        ]);
        let jets = [jet(0.0, 0.5), jet(1.0, -0.5), jet(-1.0, 2.0)];
        let flavours = ghost_flavours(&jets, &columns.record()).unwrap();
        assert_eq!(flavours, [(5, 0), (4, 10), (0, -1)]);
    }

    #[test]
    fn a_pair_of_partons_or_a_hadronic_tau_gives_its_code() {
        let columns = Columns::of(&[
            (5, 23, -1, -1, 60.0, 0.02, 0.51), // b and b̄ in jet A
            (-5, 23, -1, -1, 50.0, -0.03, 0.48),
            (15, 23, 3, 3, 40.0, 1.0, -0.5), // a tau in jet B, its last copy next
            (15, 2, 4, 5, 40.0, 1.0, -0.5),
            (16, 1, -1, -1, 10.0, 1.0, -0.5), // its daughters: a neutrino and a pion
            (-211, 1, -1, -1, 30.0, 1.0, -0.5),
            (-15, 23, 7, 7, 40.0, -1.0, 2.0), // a tau in jet C decaying to an electron
            (11, 1, -1, -1, 30.0, -1.0, 2.0),
        ]);
        let jets = [jet(0.0, 0.5), jet(1.0, -0.5), jet(-1.0, 2.0)];
        let flavours = ghost_flavours(&jets, &columns.record()).unwrap();
        assert_eq!(flavours, [(0, 17), (0, 15), (0, -1)]);
    }

    #[test]
    fn the_hardest_ghosts_decide_and_only_valid_ones_count() {
        let mut columns = Columns::of(&[
            (5, 23, -1, -1, 60.0, 0.02, 0.51), // jet A: b, g, b̄ by PT; the b leads
            (21, 23, -1, -1, 50.0, -0.02, 0.49),
            (-5, 23, -1, -1, 40.0, 0.03, 0.52),
            (521, 2, -1, -1, 30.0, 0.0, 0.5), // a B+ and a D0 in jet A: b wins
            (421, 2, -1, -1, 30.0, 0.01, 0.5),
            (13, 23, -1, -1, 40.0, 1.0, -0.5), // jet B: a lone μ⁻
            (11, 23, -1, -1, 40.0, -1.0, 2.0), // jet C: an e⁻e⁺ pair
            (-11, 23, -1, -1, 30.0, -1.0, 2.05),
            (15, 23, 9, 9, 40.0, 2.0, -2.0), // jet D: a τ whose last copy gives an e: no ghost
            (15, 2, 10, 10, 40.0, 2.0, -2.0),
            (11, 1, -1, -1, 30.0, 2.0, -2.0),
            (511, 2, -1, -1, 0.0, 2.0, -2.0), // and a B0 of PT 0 pointing into it: no ghost
        ]);
        // The PT-0 B0's momentum points into jet D all the same.
        let into_d = P4::from_pt_eta_phi_m(30.0, 2.0, -2.0, 5.0);
        for (k, v) in [into_d.px, into_d.py, into_d.pz, into_d.e]
            .into_iter()
            .enumerate()
        {
            columns.f32s[k][11] = v as f32;
        }
        let jets = [
            jet(0.0, 0.5),
            jet(1.0, -0.5),
            jet(-1.0, 2.0),
            jet(2.0, -2.0),
        ];
        let flavours = ghost_flavours(&jets, &columns.record()).unwrap();
        assert_eq!(flavours, [(5, 0), (0, 13), (0, 23), (0, -1)]);
    }

    #[test]
    fn a_jet_of_ghosts_alone_is_matched_when_nearest() {
        // The axis given is 0.5 from the jet's particles, where a gluon's ghost makes a jet
        // of its own: FastJet's inclusive jets above 0 GeV include it, and it is the match.
        let columns = Columns::of(&[(21, 23, -1, -1, 60.0, 0.0, 1.0)]);
        let mut shifted = jet(0.0, 0.5);
        shifted.phi = 1.0;
        let flavours = ghost_flavours(&[shifted], &columns.record()).unwrap();
        assert_eq!(flavours, [(0, 10)]);
    }

    #[test]
    fn a_jet_farther_than_the_match_radius_from_every_new_jet_is_unmatched() {
        let columns = Columns::of(&[(5, 23, -1, -1, 60.0, 0.0, 0.8)]);
        // The axis given is 0.3 from the jet its particles make.
        let mut shifted = jet(0.0, 0.8);
        shifted.phi = 0.5;
        let flavours = ghost_flavours(&[shifted, jet(0.0, 0.8)], &columns.record()).unwrap();
        assert_eq!(flavours, [(0, -1), (0, 0)]);
    }

    #[test]
    fn a_non_finite_momentum_names_the_ghost_or_the_jet() {
        let mut columns = Columns::of(&[(5, 23, -1, -1, 60.0, 0.0, 0.8)]);
        columns.f32s[0][0] = f32::NAN;
        let e = ghost_flavours(&[jet(0.0, 0.8)], &columns.record()).unwrap_err();
        assert!(e.contains("generator particle 0 (a ghost)"), "{e}");
        let columns = Columns::of(&[]);
        let mut bad = jet(0.0, 0.8);
        bad.constituents[2].e = f64::INFINITY;
        let e = ghost_flavours(&[jet(1.0, 0.0), bad], &columns.record()).unwrap_err();
        assert!(e.contains("particle-flow constituent 2 of jet 1"), "{e}");
    }

    #[test]
    fn a_leading_opposite_sign_pair_of_one_kind_gives_its_pair_code() {
        for (pids, code) in [
            (&[5, -5][..], 17),
            (&[-4, 4], 18),
            (&[3, -3, 21], 19),
            (&[1, -1], 20),
            (&[2, -2], 21),
            (&[21, 21, 5], 22),
            (&[11, -11], 23),
            (&[-13, 13], 24),
            (&[15, -15], 25),
        ] {
            assert_eq!(parton_flavour(pids), code, "{pids:?}");
        }
    }

    #[test]
    fn otherwise_the_leader_decides() {
        for (pids, code) in [
            (&[5][..], 0),
            (&[-5, 21], 1),
            (&[4, 4], 2),
            (&[-4], 3),
            (&[3, 21], 4),
            (&[-3], 5),
            (&[1, 2], 6),
            (&[-1], 7),
            (&[2, -1], 8),
            (&[-2], 9),
            (&[21, 5], 10),
            (&[11, 5, -5], 11),
            (&[-11, 5, -5], 12),
            (&[13], 13),
            (&[-13, -13], 14),
            (&[15, 21, 21], 15),
            (&[-15], 16),
            (&[5, 3], 0),
        ] {
            assert_eq!(parton_flavour(pids), code, "{pids:?}");
        }
    }

    #[test]
    fn a_top_or_nothing_is_invalid() {
        assert_eq!(parton_flavour(&[]), PARTON_INVALID);
        assert_eq!(parton_flavour(&[6, -6]), PARTON_INVALID);
        assert_eq!(parton_flavour(&[-6, 5]), PARTON_INVALID);
        assert_eq!(parton_flavour(&[-21]), PARTON_INVALID, "no antigluon");
    }

    #[test]
    fn delta_r_folds_phi() {
        let pi = std::f64::consts::PI;
        assert!((delta_r(0.0, pi - 0.05, 0.0, -pi + 0.05) - 0.1).abs() < 1e-12);
        assert!((delta_r(1.0, 0.0, 0.0, 0.0) - 1.0).abs() < 1e-12);
    }
}
