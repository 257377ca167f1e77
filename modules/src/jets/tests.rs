//! Tests of the clustering producers through the module harness.

use super::*;
use hh4b_framework::arrow::datatypes::{Float32Type, Int32Type};
use hh4b_framework::harness::{BatchBuilder, configure, produce};

/// Particles of two events: event 0 has two jets, event 1 none.
fn events() -> hh4b_framework::EventBatch {
    let p = |pt: f32, eta: f32, phi: f32| {
        [
            pt * phi.cos(),
            pt * phi.sin(),
            pt * eta.sinh(),
            pt * eta.cosh(),
        ]
    };
    let e0 = [
        p(60.0, 0.0, 1.0),
        p(30.0, 0.1, 1.1),
        p(40.0, 2.0, -2.0),
        p(1.0, 3.0, 0.0),
    ];
    let col = |k: usize| e0.iter().map(|q| q[k]).collect::<Vec<f32>>();
    let (px, py, pz, e) = (col(0), col(1), col(2), col(3));
    BatchBuilder::new(2)
        .list_f32("part_px", &[&px, &[]])
        .list_f32("part_py", &[&py, &[]])
        .list_f32("part_pz", &[&pz, &[]])
        .list_f32("part_energy", &[&e, &[]])
        .build()
}

#[test]
fn anti_kt_products_follow_the_contract() {
    let ak4: AntiKt = configure("radius = 0.4\npt_min = 20.0").unwrap();
    let out = produce(&ak4, "ak4", &events()).unwrap();
    let pt = out.jagged::<Float32Type>("ak4.pt").unwrap();
    assert_eq!(pt.count(0), 2);
    assert!(pt.event(0)[0] > pt.event(0)[1], "sorted by pT");
    assert!((pt.event(0)[0] - 89.9).abs() < 0.2);
    assert_eq!(pt.count(1), 0);
    let n = out.jagged::<Int32Type>("ak4.n_constituents").unwrap();
    assert_eq!(n.event(0), &[2, 1]);
    let c = out.jagged::<Int32Type>("ak4.constituents").unwrap();
    assert_eq!(c.event(0), &[0, 1, 2]);
    let phi = out.jagged::<Float32Type>("ak4.phi").unwrap();
    assert!((phi.event(0)[1] + 2.0).abs() < 1e-5, "φ in (−π, π]");
    assert!(!out.has_column("ak4.sd_mass"));
}

#[test]
fn eta_max_and_substructure_products() {
    let ak8: AntiKt = configure(
        "radius = 0.8\neta_max = 1.5\nsoft_drop = { beta = 0.0, z_cut = 0.1, r0 = 0.8 }\n\
         trimming = { r_sub = 0.2, pt_fraction = 0.03 }",
    )
    .unwrap();
    let out = produce(&ak8, "ak8", &events()).unwrap();
    let m = out.jagged::<Float32Type>("ak8.mass").unwrap();
    assert_eq!(m.count(0), 1, "jets at η 2 and 3 are cut");
    let sd = out.jagged::<Float32Type>("ak8.sd_mass").unwrap();
    let tr = out.jagged::<Float32Type>("ak8.trimmed_mass").unwrap();
    // Both halves pass z_cut and 3%: nothing is groomed away.
    assert!((sd.event(0)[0] - m.event(0)[0]).abs() < 1e-3);
    assert!((tr.event(0)[0] - m.event(0)[0]).abs() < 1e-3);
}

#[test]
fn the_other_algorithms_share_the_code() {
    let ca: CambridgeAachen = configure("radius = 0.4\npt_min = 20.0").unwrap();
    let kt: Kt = configure("radius = 0.4\npt_min = 20.0").unwrap();
    for out in [
        produce(&ca, "ca", &events()).unwrap(),
        produce(&kt, "kt", &events()).unwrap(),
    ] {
        let name = out
            .column_names()
            .find(|c| c.ends_with(".n_constituents"))
            .unwrap()
            .to_string();
        assert_eq!(out.jagged::<Int32Type>(&name).unwrap().event(0), &[2, 1]);
    }
}

#[test]
fn bad_input_names_the_event_and_columns() {
    let ak4: AntiKt = configure("radius = 0.4").unwrap();
    let events = BatchBuilder::new(2)
        .list_f32("part_px", &[&[1.0], &[f32::NAN]])
        .list_f32("part_py", &[&[1.0], &[1.0]])
        .list_f32("part_pz", &[&[1.0], &[1.0]])
        .list_f32("part_energy", &[&[2.0], &[2.0]])
        .build();
    let err = produce(&ak4, "ak4", &events).unwrap_err();
    assert_eq!(err.row(), Some(1));
    assert!(err.to_string().contains("part_px"), "{err}");
    let ragged = BatchBuilder::new(1)
        .list_f32("part_px", &[&[1.0, 2.0]])
        .list_f32("part_py", &[&[1.0]])
        .list_f32("part_pz", &[&[1.0]])
        .list_f32("part_energy", &[&[2.0]])
        .build();
    let err = produce(&ak4, "ak4", &ragged).unwrap_err();
    assert!(err.to_string().contains("'part_py' has 1 entries"), "{err}");
    for energy in [0.0, -5.0] {
        let unphysical = BatchBuilder::new(1)
            .list_f32("part_px", &[&[1.0, 0.0]])
            .list_f32("part_py", &[&[1.0, 0.0]])
            .list_f32("part_pz", &[&[1.0, 0.0]])
            .list_f32("part_energy", &[&[2.0, energy]])
            .build();
        let err = produce(&ak4, "ak4", &unphysical).unwrap_err().to_string();
        assert!(
            err.contains(&format!(
                "entry 1 of 'part_energy' is {energy}: particles need a positive energy"
            )),
            "{err}"
        );
    }
}

#[test]
fn hadron_flavour_reads_the_b_hadron_columns() {
    let ak4: AntiKt = configure("radius = 0.4\npt_min = 20.0\nhadron_flavour = true").unwrap();
    let names: Vec<String> = hh4b_framework::Producer::consumes(&ak4)
        .into_iter()
        .map(|c| c.name)
        .collect();
    assert!(names.contains(&"gen_bhadron_energy".to_string()));
    let b = |pt: f32, eta: f32, phi: f32, k: usize| {
        [
            pt * phi.cos(),
            pt * phi.sin(),
            pt * eta.sinh(),
            pt * eta.cosh(),
        ][k]
    };
    let mut ev = events();
    for (k, c) in ["px", "py", "pz", "energy"].iter().enumerate() {
        let col = BatchBuilder::new(2)
            .list_f32("x", &[&[b(20.0, 2.05, -2.0, k)], &[b(5.0, 0.0, 0.0, k)]])
            .build();
        ev.insert(
            &format!("gen_bhadron_{c}"),
            col.column("x").unwrap().clone(),
        )
        .unwrap();
    }
    let out = produce(&ak4, "ak4", &ev).unwrap();
    let f = out.jagged::<Int32Type>("ak4.hadron_flavour").unwrap();
    assert_eq!(f.event(0), &[0, 5]);
    assert!(f.event(1).is_empty());
}

#[test]
fn bad_parameters_are_refused() {
    assert!(configure::<AntiKt>("radius = 0.0").unwrap_err()[0].contains("radius"));
    assert!(configure::<AntiKt>("radius = 0.4\npt_min = -1.0").unwrap_err()[0].contains("pt_min"));
    assert!(
        configure::<AntiKt>("radius = 0.8\nsoft_drop = { beta = 0.0, z_cut = 1.5, r0 = 0.8 }")
            .unwrap_err()[0]
            .contains("z_cut")
    );
    assert!(configure::<AntiKt>("radius = 0.4\nradiuss = 1").is_err());
}

#[test]
fn products_do_not_depend_on_the_thread_count() {
    // 48 events of 120 pseudo-random particles each.
    let mut state = 12345u64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut cols: [Vec<Vec<f32>>; 4] = Default::default();
    for _ in 0..48 {
        let mut ev: [Vec<f32>; 4] = Default::default();
        for _ in 0..120 {
            let (pt, eta, phi) = (
                0.5 + 80.0 * uniform().powi(3),
                8.0 * uniform() - 4.0,
                6.3 * uniform(),
            );
            let p = [
                pt * phi.cos(),
                pt * phi.sin(),
                pt * eta.sinh(),
                pt * eta.cosh(),
            ];
            (0..4).for_each(|k| ev[k].push(p[k]));
        }
        (0..4).for_each(|k| cols[k].push(std::mem::take(&mut ev[k])));
    }
    let mut b = BatchBuilder::new(48);
    for (k, name) in ["part_px", "part_py", "part_pz", "part_energy"]
        .iter()
        .enumerate()
    {
        let slices: Vec<&[f32]> = cols[k].iter().map(|v| v.as_slice()).collect();
        b = b.list_f32(name, &slices);
    }
    let events = b.build();
    let ak8: AntiKt = configure(
        "radius = 0.8\npt_min = 10.0\nsoft_drop = { beta = 0.0, z_cut = 0.1, r0 = 0.8 }\n\
         trimming = { r_sub = 0.2, pt_fraction = 0.03 }",
    )
    .unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| produce(&ak8, "ak8", &events).unwrap())
    };
    let (one, three) = (run(1), run(3));
    let names: Vec<String> = one.column_names().map(String::from).collect();
    assert!(
        one.jagged::<Int32Type>("ak8.n_constituents")
            .unwrap()
            .iter()
            .any(|n| !n.is_empty())
    );
    for name in names {
        assert_eq!(
            one.column(&name).unwrap().to_data(),
            three.column(&name).unwrap().to_data(),
            "{name}"
        );
    }
}
