//! `gen_part_boson`: the truth boson each candidate comes from, traced through the generator
//! record. The paper's ntupler has no such column (it traces only the b hadrons, NTUPLER.md
//! §8); this is the per-particle truth a physicist trains or validates a particle-level
//! classifier with, as the toy's `gen_part_parton` / `gen_parton_mother` are.
//!
//! The rule: a candidate's generator particles are those its `Particles` references point to
//! (by `fUniqueID`; pile-up particles are not in the record and count for nothing). From each,
//! the mothers are followed up to the first Higgs boson on every path; that boson's copies are
//! followed up (`M1` of the same PDG id) to the hard-process one (status 22), which is
//! `gen_higgs1` or `gen_higgs2`. The value is 1 or 2 for the one boson reached, 3 when both
//! are, 0 for neither (the underlying event, radiation from the beams). Both could happen for
//! a neutral candidate whose calorimeter cell took particles of each boson, or for hadrons of a
//! string that colour reconnection joined across the two bosons' partons; the example has
//! none (of its 1 188 candidates 165 come from the first boson, 243 from the second, 780 from
//! neither; 228 of the 269 in the leading fat jets from one boson).
//!
//! Mothers: `M1` and `M2`, and where `M2 > M1` the particles between them whose daughters
//! `D1..=D2` include the particle. Delphes' HepMC reader (the paper's samples went Pythia →
//! HepMC → Delphes) stores the first and the last incoming particle of the production vertex
//! as `M1` and `M2`, and a vertex's outgoing particles next to each other as `D1..=D2`: a
//! string's hadrons have its partons, copied next to each other, as mothers, and all of
//! `M1..=M2` are mothers; but a particle of two mothers far apart (a status-73 particle of the
//! example's event 3 has mothers 374 and 402) would otherwise take in what lies between (there,
//! both Higgs bosons' copies).

use super::ntupler::{GenRecord, HARD_STATUS, HIGGS_PIDS};
use std::collections::HashMap;

/// The branch of the candidates' references to generator particles.
pub(super) const PARTICLE_REFS: &str = "ParticleFlowCandidate.Particles";
/// The branch of the generator particles' unique ids.
pub(super) const PARTICLE_IDS: &str = "Particle.fUniqueID";

/// Bit 1 for `gen_higgs1`, bit 2 for `gen_higgs2`.
type Bosons = u8;

/// The bosons each particle of one event's generator record descends from.
pub(super) struct ParticleBosons {
    of: Vec<Bosons>,
}

impl ParticleBosons {
    /// Traces every particle of `record`; `pair` are the indices of `gen_higgs1` and
    /// `gen_higgs2` (none: nothing descends from them).
    pub(super) fn trace(record: &GenRecord, pair: Option<[usize; 2]>) -> Self {
        let n = record.len();
        let mut of: Vec<Option<Bosons>> = vec![None; n];
        let mut in_progress = vec![false; n];
        for start in 0..n {
            // Depth first with an explicit stack: a particle is done once its mothers are.
            let mut stack = vec![start];
            while let Some(&i) = stack.last() {
                if of[i].is_some() {
                    stack.pop();
                    continue;
                }
                if let Some(boson) = higgs(record, i, pair) {
                    of[i] = Some(boson);
                    stack.pop();
                    continue;
                }
                in_progress[i] = true;
                let pending: Vec<usize> = mothers(record, i)
                    .filter(|&m| of[m].is_none() && !in_progress[m])
                    .collect();
                if pending.is_empty() {
                    // A mother still in progress is on a loop (a damaged record): nothing.
                    let bosons = mothers(record, i).fold(0, |b, m| b | of[m].unwrap_or(0));
                    of[i] = Some(bosons);
                    in_progress[i] = false;
                    stack.pop();
                } else {
                    stack.extend(pending);
                }
            }
        }
        ParticleBosons {
            of: of.into_iter().map(|b| b.unwrap_or(0)).collect(),
        }
    }

    /// The number of particles traced.
    pub(super) fn len(&self) -> usize {
        self.of.len()
    }

    /// A candidate's value from the unique ids its references hold; `index` finds a
    /// generator particle by its unique id.
    pub(super) fn candidate(&self, refs: &[u32], index: &HashMap<u32, usize>) -> i32 {
        let bosons = refs
            .iter()
            .filter_map(|id| index.get(id))
            .fold(0, |b, &i| b | self.of[i]);
        i32::from(bosons)
    }
}

/// Particle `i`'s own boson bit if it is a Higgs boson (0 for one that is neither of `pair`),
/// `None` if it is not a Higgs.
fn higgs(record: &GenRecord, i: usize, pair: Option<[usize; 2]>) -> Option<Bosons> {
    if !HIGGS_PIDS.contains(&record.pid[i].abs()) {
        return None;
    }
    let mut copy = i;
    for _ in 0..record.len() {
        if record.status[copy] == HARD_STATUS {
            break;
        }
        match record.index(record.m1[copy]) {
            Some(m) if record.pid[m] == record.pid[copy] => copy = m,
            _ => break,
        }
    }
    Some(match pair {
        Some([a, _]) if copy == a => 1,
        Some([_, b]) if copy == b => 2,
        _ => 0,
    })
}

/// The mothers of particle `i`: `M1`, `M2`, and where `M2 > M1` the particles between them
/// that have `i` among their daughters.
fn mothers<'a>(record: &'a GenRecord, i: usize) -> impl Iterator<Item = usize> + 'a {
    let (m1, m2) = (record.index(record.m1[i]), record.index(record.m2[i]));
    let between = match (m1, m2) {
        (Some(a), Some(b)) if b > a => a + 1..b,
        _ => 0..0,
    };
    let ends = [m1, m2.filter(|&b| Some(b) != m1)].into_iter().flatten();
    ends.chain(between.filter(move |&m| record.daughters(m).any(|d| d == i)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two Higgs bosons (1, 2; a copy 3 of the first) decaying to b quarks (4, 5), a gluon from
    /// the beam (6), the string's copies of 4, 6, 5 (7, 8, 9), hadrons from ranges of them
    /// (10: 7..=8, 11: 7..=9), one from the gluon alone (12), a loop (13 ↔ 14), and a photon of
    /// two mothers far apart (15: 4 and 6, the second boson's 5 between them not its mother).
    fn record() -> Vec<[i32; 3]> {
        // [pid, status, m1], m2 below
        vec![
            [2212, 4, -1],
            [25, 22, 0],
            [25, 22, 0],
            [25, 44, 1],
            [5, 23, 3],
            [-5, 23, 2],
            [21, 43, 0],
            [5, 71, 4],
            [21, 71, 6],
            [-5, 71, 5],
            [211, 1, 7],
            [111, 2, 7],
            [22, 1, 8],
            [211, 1, 14],
            [211, 1, 13],
            [22, 73, 4],
        ]
    }

    #[test]
    fn candidates_get_the_bosons_their_particles_descend_from() {
        let rows = record();
        let pid: Vec<i32> = rows.iter().map(|r| r[0]).collect();
        let status: Vec<i32> = rows.iter().map(|r| r[1]).collect();
        let m1: Vec<i32> = rows.iter().map(|r| r[2]).collect();
        let mut m2 = vec![-1; rows.len()];
        (m2[10], m2[11], m2[15]) = (8, 9, 6);
        // The daughters the ranges rely on: the string's partons' hadrons.
        let (mut d1, mut d2) = (vec![-1; rows.len()], vec![-1; rows.len()]);
        for (m, first, last) in [(7, 10, 11), (8, 10, 12), (9, 11, 11)] {
            (d1[m], d2[m]) = (first, last);
        }
        let none = vec![0; rows.len()];
        let zeros = vec![0f32; rows.len()];
        let record = GenRecord {
            pid: &pid,
            status: &status,
            m1: &m1,
            m2: &m2,
            d1: &d1,
            d2: &d2,
            charge: &none,
            f32: [&zeros; 8],
        };
        let bosons = ParticleBosons::trace(&record, Some([1, 2]));
        // Unique ids 100 + index; 999 is a pile-up particle, not in the record.
        let index: HashMap<u32, usize> = (0..rows.len()).map(|i| (100 + i as u32, i)).collect();
        let of = |refs: &[u32]| bosons.candidate(refs, &index);
        assert_eq!(
            of(&[110]),
            1,
            "a string of the first boson's b and a beam gluon"
        );
        assert_eq!(of(&[111]), 3, "a string joining both bosons' quarks");
        assert_eq!(
            of(&[112, 999]),
            0,
            "the beam gluon's hadron and a pile-up particle"
        );
        assert_eq!(
            of(&[105, 112]),
            2,
            "a tower of the second boson's b and the gluon"
        );
        assert_eq!(of(&[113]), 0, "a loop in the record counts for nothing");
        assert_eq!(
            of(&[115]),
            1,
            "a particle between two mothers is no mother unless it has the daughter"
        );
        assert_eq!(of(&[]), 0);
        let no_pair = ParticleBosons::trace(&record, None);
        assert_eq!(no_pair.candidate(&[111], &index), 0);
    }
}
