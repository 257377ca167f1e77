//! Tests of the tiled clustering, including a brute-force O(N³) cross-check.

use super::*;
use crate::definition::Algorithm;

#[test]
fn empty_input_gives_no_jets() {
    let def = JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap();
    let seq = ClusterSequence::new(&[], &def).unwrap();
    assert!(seq.inclusive_jets(0.0).is_empty());
}

#[test]
fn nan_input_is_named() {
    let def = JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap();
    let p = [
        PseudoJet::massless(1.0, 0.0, 0.0),
        PseudoJet::new(f64::NAN, 0.0, 0.0, 1.0),
    ];
    let err = ClusterSequence::new(&p, &def).unwrap_err();
    assert!(matches!(err, JetError::NonFinite { index: 1, .. }), "{err}");
}

#[test]
fn pairs_closer_than_r_merge_and_far_ones_do_not() {
    let def = JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap();
    let p = [
        PseudoJet::massless(100.0, 0.0, 0.0),
        PseudoJet::massless(10.0, 0.3, 0.0),
        // At exactly ΔR = R the beam wins (strict ΔR² < R²): 0.4 is exact in rapidity
        // only up to rounding, so use a distance clearly outside.
        PseudoJet::massless(10.0, 0.0, 0.41),
        PseudoJet::massless(50.0, 2.0, 3.0),
    ];
    let seq = ClusterSequence::new(&p, &def).unwrap();
    let jets = seq.inclusive_jets(0.0);
    assert_eq!(jets.len(), 3);
    assert_eq!(seq.constituents(jets[0]), vec![0, 1]);
    assert_eq!(seq.constituents(jets[1]), vec![3]);
    assert_eq!(seq.constituents(jets[2]), vec![2]);
    let j = seq.jet(jets[0]);
    assert_eq!(j.px, p[0].px + p[1].px);
    // pT_min is inclusive and applied after clustering.
    assert_eq!(seq.inclusive_jets(50.0).len(), 2);
    assert_eq!(seq.inclusive_jets(50.0 + 1e-9).len(), 1);
}

#[test]
fn parents_are_ordered_harder_first() {
    let def = JetDefinition::new(Algorithm::CambridgeAachen, 1.0).unwrap();
    let p = [
        PseudoJet::massless(1.0, 0.0, 0.0),
        PseudoJet::massless(5.0, 0.1, 0.0),
    ];
    let seq = ClusterSequence::new(&p, &def).unwrap();
    let jets = seq.inclusive_jets(0.0);
    assert_eq!(seq.parents(jets[0]), Some((1, 0)));
    assert_eq!(seq.parents(0), None);
}

/// The tiled search against a direct O(N³) evaluation of the same recursion, across the
/// φ wrap and the rapidity edges, for all three algorithms and several radii.
#[test]
fn tiled_search_equals_brute_force() {
    let mut state = 0x9e3779b97f4a7c15u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for alg in [Algorithm::AntiKt, Algorithm::CambridgeAachen, Algorithm::Kt] {
        for r in [0.2, 0.4, 0.8, 1.5] {
            let p: Vec<PseudoJet> = (0..150)
                .map(|_| {
                    let pt = 0.5 + 100.0 * uniform().powi(4);
                    PseudoJet::massless(
                        pt,
                        8.0 * uniform() - 4.0,
                        std::f64::consts::TAU * uniform(),
                    )
                })
                .collect();
            let def = JetDefinition::new(alg, r).unwrap();
            let seq = ClusterSequence::new(&p, &def).unwrap();
            let mut ours: Vec<Vec<usize>> = seq
                .inclusive_jets(0.0)
                .iter()
                .map(|&j| seq.constituents(j))
                .collect();
            let mut naive = brute_force(&p, &def);
            ours.sort();
            naive.sort();
            assert_eq!(ours, naive, "{alg:?} R = {r}");
        }
    }
}

fn brute_force(p: &[PseudoJet], def: &JetDefinition) -> Vec<Vec<usize>> {
    let r2 = def.radius() * def.radius();
    let mut live: Vec<(PseudoJet, Vec<usize>)> =
        p.iter().enumerate().map(|(i, q)| (*q, vec![i])).collect();
    let mut done = Vec::new();
    while !live.is_empty() {
        let (mut best, mut bi, mut bj) = (f64::INFINITY, 0, None);
        for i in 0..live.len() {
            let si = def.scale(&live[i].0);
            if si * r2 < best {
                (best, bi, bj) = (si * r2, i, None);
            }
            for j in i + 1..live.len() {
                let dr2 = live[i].0.squared_distance(&live[j].0);
                let d = si.min(def.scale(&live[j].0)) * dr2;
                if dr2 < r2 && d < best {
                    (best, bi, bj) = (d, i, Some(j));
                }
            }
        }
        match bj {
            None => done.push(live.swap_remove(bi).1),
            Some(j) => {
                let (q, mut c) = live.swap_remove(j);
                live[bi].0 = live[bi].0.add(&q);
                live[bi].1.append(&mut c);
            }
        }
    }
    done.into_iter()
        .map(|mut c| {
            c.sort_unstable();
            c
        })
        .collect()
}
