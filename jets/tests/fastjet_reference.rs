//! Our jets against FastJet 3.5's on the committed fixture (made by
//! `jets/scripts/fastjet_reference.py`): the same jets with the same constituents, and
//! pT, η, φ, m (and the groomed masses) equal to 1e-5 relative.

use hh4b_jets::{Algorithm, ClusterSequence, JetDefinition, PseudoJet, SoftDrop, Trimming};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

mod common;
use common::particles::read_particles;

#[derive(Deserialize)]
struct Fixture {
    collections: BTreeMap<String, Collection>,
    events: Vec<BTreeMap<String, serde_json::Value>>,
}

#[derive(Deserialize)]
struct Collection {
    algorithm: u32,
    radius: f64,
    pt_min: f64,
}

#[derive(Deserialize)]
struct RefJet {
    pt: f64,
    eta: f64,
    phi: f64,
    m: f64,
    constituents: Vec<usize>,
    sd_mass: Option<f64>,
    trimmed_mass: Option<f64>,
}

fn fixture_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures"))
}

/// The particles of every fixture event, as the float32 values FastJet was given.
fn particles() -> Vec<Vec<PseudoJet>> {
    let path = fixture_dir().join("fastjet_particles.parquet");
    read_particles(path.to_str().expect("the fixture path is UTF-8"))
}

fn algorithm(code: u32) -> Algorithm {
    // FastJet's JetAlgorithm enum: kt = 0, cambridge = 1, antikt = 2.
    match code {
        0 => Algorithm::Kt,
        1 => Algorithm::CambridgeAachen,
        2 => Algorithm::AntiKt,
        other => panic!("fixture algorithm {other} is not used here"),
    }
}

/// Relative difference, with an absolute floor for values that are zero up to rounding.
fn rel(ours: f64, theirs: f64) -> f64 {
    (ours - theirs).abs() / theirs.abs().max(1e-6)
}

#[test]
fn jets_equal_fastjets() {
    let fixture: Fixture = serde_json::from_str(
        &std::fs::read_to_string(fixture_dir().join("fastjet_reference.json")).unwrap(),
    )
    .unwrap();
    let events = particles();
    assert_eq!(events.len(), fixture.events.len());
    assert!(events.len() >= 200);
    let mut worst: BTreeMap<&str, f64> = BTreeMap::new();
    let mut n_jets = 0;
    for (name, coll) in &fixture.collections {
        let def = JetDefinition::new(algorithm(coll.algorithm), coll.radius).unwrap();
        for (e, (particles, record)) in events.iter().zip(&fixture.events).enumerate() {
            let reference: Vec<RefJet> = serde_json::from_value(record[name].clone()).unwrap();
            let seq = ClusterSequence::new(particles, &def).unwrap();
            let jets = seq.inclusive_jets(coll.pt_min);
            assert_eq!(
                jets.len(),
                reference.len(),
                "{name}, event {e}: number of jets"
            );
            for (k, (&id, r)) in jets.iter().zip(&reference).enumerate() {
                let constituents = seq.constituents(id);
                assert_eq!(constituents, r.constituents, "{name}, event {e}, jet {k}");
                let j = seq.jet(id);
                let mut check = |what: &'static str, ours: f64, theirs: f64| {
                    let d = rel(ours, theirs);
                    assert!(
                        d <= 1e-5,
                        "{name} event {e} jet {k} {what}: {ours} vs {theirs}"
                    );
                    let w = worst.entry(what).or_default();
                    *w = w.max(d);
                };
                check("pt", j.pt(), r.pt);
                check("eta", j.eta(), r.eta);
                check("phi", j.phi(), r.phi);
                check("m", j.m(), r.m);
                let parts: Vec<PseudoJet> = constituents.iter().map(|&i| particles[i]).collect();
                if let Some(sd) = r.sd_mass {
                    check("sd_mass", SoftDrop::CMS.groom(&parts).unwrap().m(), sd);
                }
                if let Some(tr) = r.trimmed_mass {
                    check(
                        "trimmed_mass",
                        Trimming::CMS.trim(j, &parts).unwrap().m(),
                        tr,
                    );
                }
                n_jets += 1;
            }
        }
    }
    eprintln!("{n_jets} jets equal FastJet's; largest relative differences: {worst:?}");
}
