//! `genpart_*` and `process_index`: the heavy bosons and top quarks of the generator record with
//! their decay products, and the process they make, as the paper's ntupler stores and counts
//! them (`shared/reference/NTUPLER.md` §8, its GP:45-183).
//!
//! In index order, skipping particles already visited:
//! - a top quark: its same-PID daughters are followed to the final copy (each marked visited);
//!   stored are that top, its b daughter, its W (or H⁺) daughter, and the daughters of that
//!   W's final copy (the W's copies marked visited too);
//! - a Z, W or Higgs boson (|PID| 23, 24, 25, 35): its final copy and that copy's daughters.
//!
//! `process_index` counts the Higgs bosons, Ws, Zs and tops among what is stored. Read as
//! written, this counts the Ws of top decays: a tt̄ event has two tops and two Ws and is −1, a
//! t-channel single top is tW (13) (NTUPLER.md, quirk 5). A sample can set its own
//! (`DelphesSource`'s `process_index`).

use super::ntupler::GenRecord;

const BOTTOM: i32 = 5;
const TOP: i32 = 6;
const Z: i32 = 23;
const W: i32 = 24;
const HIGGS: i32 = 25;
const SECOND_HIGGS: i32 = 35;
const CHARGED_HIGGS: i32 = 37;

/// The record indices the ntupler stores as `genpart_*`, in its order.
pub(super) fn stored_particles(record: &GenRecord) -> Vec<usize> {
    let mut visited = vec![false; record.len()];
    let mut stored = Vec::new();
    for i in 0..record.len() {
        if visited[i] {
            continue;
        }
        match record.pid[i].abs() {
            TOP => {
                let top = final_copy(record, i, &mut visited);
                stored.push(top);
                let with = |pids: &[i32]| {
                    record
                        .daughters(top)
                        .find(|&d| pids.contains(&record.pid[d].abs()))
                };
                stored.extend(with(&[BOTTOM]));
                if let Some(w) = with(&[W, CHARGED_HIGGS]) {
                    stored.push(w);
                    let last = final_copy(record, w, &mut visited);
                    stored.extend(record.daughters(last));
                }
            }
            Z | W | HIGGS | SECOND_HIGGS => {
                let last = final_copy(record, i, &mut visited);
                stored.push(last);
                stored.extend(record.daughters(last));
            }
            _ => {}
        }
    }
    stored
}

/// The last copy of particle `start` down its chain of daughters with its PID (the first such
/// daughter each time), marking every copy visited; a chain that comes back to a visited
/// particle (a corrupt record) ends there.
fn final_copy(record: &GenRecord, start: usize, visited: &mut [bool]) -> usize {
    let mut here = start;
    visited[here] = true;
    while let Some(next) = record
        .daughters(here)
        .find(|&d| record.pid[d] == record.pid[here] && !visited[d])
    {
        visited[next] = true;
        here = next;
    }
    here
}

/// The ntupler's process number from the stored particles' PIDs: 0 QCD, 1 W, 2 Z, 3 t, 4 tt,
/// 5 H, 10 WW, 11 WZ, 12 ZZ, 13 tW, 14 tZ, 15 WH, 16 ZH, 20 ttW, 21 ttZ, 22 ttH, 100 HH, else −1.
pub(super) fn process_index(record: &GenRecord, stored: &[usize]) -> i32 {
    let count = |pids: &[i32]| {
        stored
            .iter()
            .filter(|&&i| pids.contains(&record.pid[i].abs()))
            .count()
    };
    let higgs = count(&[HIGGS, SECOND_HIGGS]);
    match (higgs, count(&[W]), count(&[Z]), count(&[TOP])) {
        (0, 0, 0, 0) => 0,
        (0, 1, 0, 0) => 1,
        (0, 0, 1, 0) => 2,
        (0, 0, 0, 1) => 3,
        (0, 0, 0, 2) => 4,
        (1, 0, 0, 0) => 5,
        (0, 2, 0, 0) => 10,
        (0, 1, 1, 0) => 11,
        (0, 0, 2, 0) => 12,
        (0, 1, 0, 1) => 13,
        (0, 0, 1, 1) => 14,
        (1, 1, 0, 0) => 15,
        (1, 0, 1, 0) => 16,
        (0, 1, 0, 2) => 20,
        (0, 0, 1, 2) => 21,
        (1, 0, 0, 2) => 22,
        (2, 0, 0, 0) => 100,
        _ => -1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record from (PID, D1, D2) per particle; no mothers, zero momenta but for
    /// PT = 10 + index, so that the stored order can be read back.
    struct Record {
        pid: Vec<i32>,
        d1: Vec<i32>,
        d2: Vec<i32>,
        zeros: Vec<i32>,
        pt: Vec<f32>,
        nothing: Vec<f32>,
    }

    impl Record {
        fn new(particles: &[(i32, i32, i32)]) -> Self {
            let n = particles.len();
            Record {
                pid: particles.iter().map(|p| p.0).collect(),
                d1: particles.iter().map(|p| p.1).collect(),
                d2: particles.iter().map(|p| p.2).collect(),
                zeros: vec![0; n],
                pt: (0..n).map(|i| 10.0 + i as f32).collect(),
                nothing: vec![0.0; n],
            }
        }

        fn view(&self) -> GenRecord<'_> {
            let z = &self.nothing[..];
            GenRecord {
                pid: &self.pid,
                status: &self.zeros,
                m1: &self.zeros,
                m2: &self.zeros,
                d1: &self.d1,
                d2: &self.d2,
                charge: &self.zeros,
                f32: [z, z, z, z, &self.pt, z, z, z],
            }
        }
    }

    fn process(particles: &[(i32, i32, i32)]) -> (Vec<usize>, i32) {
        let record = Record::new(particles);
        let view = record.view();
        let stored = stored_particles(&view);
        let index = process_index(&view, &stored);
        (stored, index)
    }

    #[test]
    fn two_higgs_chains_are_stored_at_their_final_copies_and_make_hh() {
        // 0 → 2 → 4 and 1 → 3 → 5: copies of two Higgs bosons; 4 → (6, 7), 5 → (8, 9) b b̄.
        let (stored, index) = process(&[
            (25, 2, 2),
            (25, 3, 3),
            (25, 4, 4),
            (25, 5, 5),
            (25, 6, 7),
            (25, 8, 9),
            (5, -1, -1),
            (-5, -1, -1),
            (5, -1, -1),
            (-5, -1, -1),
        ]);
        assert_eq!(stored, [4, 6, 7, 5, 8, 9]);
        assert_eq!(index, 100);
    }

    #[test]
    fn a_top_stores_its_b_its_w_and_the_final_ws_daughters() {
        // t (0) → t (1) → b (2), W⁺ (3); W⁺ (3) → W⁺ (4) → u (5), d̄ (6).
        let top = [
            (6, 1, 1),
            (6, 2, 3),
            (5, -1, -1),
            (24, 4, 4),
            (24, 5, 6),
            (2, -1, -1),
            (-1, -1, -1),
        ];
        let (stored, index) = process(&top);
        assert_eq!(stored, [1, 2, 3, 5, 6]);
        assert_eq!(
            index, 13,
            "a single top counts its W: tW, as the ntupler does"
        );
        // Two such tops: two tops and two Ws, which the ntupler's table does not have.
        let shifted = |(pid, d1, d2): (i32, i32, i32)| {
            let move_on = |d: i32| if d >= 0 { d + 7 } else { d };
            (-pid, move_on(d1), move_on(d2))
        };
        let tt: Vec<_> = top
            .iter()
            .copied()
            .chain(top.iter().copied().map(shifted))
            .collect();
        assert_eq!(process(&tt).1, -1);
    }

    #[test]
    fn the_table_of_processes() {
        let gluons = [(21, -1, -1), (21, -1, -1)];
        assert_eq!(process(&gluons), (vec![], 0));
        assert_eq!(process(&[(24, 1, 2), (2, -1, -1), (-1, -1, -1)]).1, 1);
        assert_eq!(process(&[(23, -1, -1)]).1, 2);
        assert_eq!(process(&[(23, -1, -1), (23, -1, -1)]).1, 12);
        assert_eq!(
            process(&[(23, 2, 3), (25, 4, 5), (5, -1, -1), (-5, -1, -1)]).1,
            16
        );
        assert_eq!(process(&[(35, -1, -1)]).1, 5);
        assert_eq!(process(&[(25, -1, -1); 3]).1, -1);
    }

    #[test]
    fn a_record_whose_daughters_come_back_ends() {
        // 0 → 1 → 0: a cycle of copies, as a corrupt file could hold.
        let (stored, index) = process(&[(23, 1, 1), (23, 0, 0)]);
        assert_eq!(
            stored,
            [1, 0],
            "the final copy, then its daughter: the first copy"
        );
        assert_eq!(index, 12);
    }
}
