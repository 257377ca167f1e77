//! Acceptance tests of the toy generator through its public API (issue 3).

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Int32Type};
use arrow_array::{Array, RecordBatch};
use hh4b_toygen::{Generator, Process};

/// Per-event lists of a List<Float32> column.
fn f32_lists(batch: &RecordBatch, name: &str) -> Vec<Vec<f32>> {
    let list = batch.column_by_name(name).expect(name).as_list::<i32>();
    (0..list.len())
        .map(|i| {
            list.value(i)
                .as_primitive::<Float32Type>()
                .values()
                .to_vec()
        })
        .collect()
}

/// Per-event lists of a List<Int32> column.
fn i32_lists(batch: &RecordBatch, name: &str) -> Vec<Vec<i32>> {
    let list = batch.column_by_name(name).expect(name).as_list::<i32>();
    (0..list.len())
        .map(|i| list.value(i).as_primitive::<Int32Type>().values().to_vec())
        .collect()
}

/// A Float32 event column.
fn f32_column(batch: &RecordBatch, name: &str) -> Vec<f32> {
    let col = batch.column_by_name(name).expect(name);
    col.as_primitive::<Float32Type>().values().to_vec()
}

/// Invariant mass of the particles of event `ev` selected by `keep(particle index)`.
fn mass_of(
    px: &[Vec<f32>],
    py: &[Vec<f32>],
    pz: &[Vec<f32>],
    e: &[Vec<f32>],
    ev: usize,
    keep: impl Fn(usize) -> bool,
) -> f64 {
    let mut s = [0.0f64; 4];
    for i in (0..px[ev].len()).filter(|i| keep(*i)) {
        for (acc, col) in s.iter_mut().zip([px, py, pz, e]) {
            *acc += f64::from(col[ev][i]);
        }
    }
    (s[3] * s[3] - s[0] * s[0] - s[1] * s[1] - s[2] * s[2])
        .max(0.0)
        .sqrt()
}

/// Median of a sample.
fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

#[test]
fn same_seed_gives_the_same_events_however_the_range_is_split() {
    for process in Process::all() {
        let g = Generator::new(process, 1234);
        let whole = g.generate_batch(100, 30).expect("batch");
        assert_eq!(whole.schema(), Generator::schema());
        let mut offset = 0;
        for len in [7, 1, 0, 22] {
            let part = g.generate_batch(100 + offset as u64, len).expect("batch");
            assert_eq!(
                part,
                whole.slice(offset, len),
                "{process} split at {offset}+{len}"
            );
            offset += len;
        }
        let other_seed = Generator::new(process, 1235)
            .generate_batch(100, 30)
            .expect("batch");
        assert_ne!(
            f32_column(&other_seed, "pfcand_sum_energy"),
            f32_column(&whole, "pfcand_sum_energy")
        );
    }
}

#[test]
fn threads_sharing_one_generator_produce_the_same_events() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Generator>();
    let g = Generator::new(Process::Ttbar, 99);
    let whole = g.generate_batch(0, 40).expect("batch");
    let quarters: Vec<RecordBatch> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4u64)
            .map(|k| {
                let g = &g;
                s.spawn(move || g.generate_batch(10 * k, 10).expect("batch"))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    for (k, part) in quarters.iter().enumerate() {
        assert_eq!(*part, whole.slice(10 * k, 10));
    }
}

#[test]
fn event_range_beyond_i64_is_an_error() {
    let g = Generator::new(Process::Qcd, 1);
    assert!(g.generate_batch(u64::MAX - 1, 5).is_err());
    assert!(g.generate_batch(i64::MAX as u64, 1).is_err());
    assert_eq!(g.generate_batch(5, 0).expect("empty batch").num_rows(), 0);
}

#[test]
fn hh4b_particles_reconstruct_the_boson_masses_within_the_smearing() {
    let batch = Generator::new(Process::Hh4b, 7)
        .generate_batch(0, 400)
        .expect("batch");
    let [px, py, pz, e] =
        ["part_px", "part_py", "part_pz", "part_energy"].map(|c| f32_lists(&batch, c));
    let parton = i32_lists(&batch, "gen_part_parton");
    let mother = i32_lists(&batch, "gen_parton_mother");
    let m_hh = f32_column(&batch, "gen_dihiggs_mass");
    let (mut pair_ratio, mut higgs_ratio) = (Vec::new(), Vec::new());
    for ev in 0..batch.num_rows() {
        // Everything but the soft remnant (parton -1) and the initial-state radiation
        // (partons without a mother resonance).
        let from = |i: usize, want: &dyn Fn(i32) -> bool| {
            let k = parton[ev][i];
            k >= 0 && want(mother[ev][k as usize])
        };
        let m = mass_of(&px, &py, &pz, &e, ev, |i| from(i, &|m| m >= 0));
        pair_ratio.push(m / f64::from(m_hh[ev]));
        for h in 0..2 {
            let m = mass_of(&px, &py, &pz, &e, ev, |i| from(i, &|m| m == h));
            higgs_ratio.push(m / 125.0);
        }
    }
    let within = |xs: &[f64], tol: f64| {
        xs.iter().filter(|r| (**r - 1.0).abs() < tol).count() as f64 / xs.len() as f64
    };
    // Losses: neutrinos of semileptonic decays, particles beyond |eta| = 5, muons beyond the
    // tracker; the energy smearing spreads the rest by a few per cent.
    let (mp, mh) = (median(pair_ratio.clone()), median(higgs_ratio.clone()));
    eprintln!(
        "hh4b: median m/m_HH {mp:.4}, within 8% {:.3}; median m/125 {mh:.4}, within 10% {:.3}, 2% {:.3}",
        within(&pair_ratio, 0.08),
        within(&higgs_ratio, 0.10),
        within(&higgs_ratio, 0.02)
    );
    assert!((mp - 1.0).abs() < 0.02, "median m_reco / m_HH = {mp}");
    assert!((mh - 1.0).abs() < 0.03, "median m_reco / 125 = {mh}");
    assert!(
        within(&pair_ratio, 0.08) > 0.75,
        "{}",
        within(&pair_ratio, 0.08)
    );
    assert!(
        within(&higgs_ratio, 0.10) > 0.70,
        "{}",
        within(&higgs_ratio, 0.10)
    );
    // ... but not exactly: the smearing is there.
    assert!(within(&higgs_ratio, 0.002) < 0.3);
}

#[test]
fn tracks_from_heavy_flavour_decays_are_displaced() {
    let batch = Generator::new(Process::Hh4b, 8)
        .generate_batch(0, 200)
        .expect("batch");
    let [d0, d0err, disp] =
        ["part_d0val", "part_d0err", "gen_part_displacement"].map(|c| f32_lists(&batch, c));
    let [dz, dzerr] = ["part_dzval", "part_dzerr"].map(|c| f32_lists(&batch, c));
    let charge = i32_lists(&batch, "part_charge");
    let origin = i32_lists(&batch, "gen_part_origin");
    let (mut from_b, mut prompt) = (Vec::new(), Vec::new());
    for ev in 0..batch.num_rows() {
        for i in 0..d0[ev].len() {
            if charge[ev][i] == 0 {
                // Neutrals carry no track: Delphes writes zeros.
                assert_eq!([d0[ev][i], d0err[ev][i], dz[ev][i], dzerr[ev][i]], [0.0; 4]);
                continue;
            }
            assert!(d0err[ev][i] > 0.0 && dzerr[ev][i] > 0.0);
            let significance = f64::from((d0[ev][i] / d0err[ev][i]).abs());
            match origin[ev][i] {
                0 => {
                    assert_eq!(disp[ev][i], 0.0);
                    prompt.push(significance)
                }
                // B-hadron decay products (521 is the toy's placeholder id for every B).
                521 => {
                    assert!(disp[ev][i] > 0.0);
                    from_b.push(significance)
                }
                _ => {}
            }
        }
    }
    let tail = |xs: &[f64]| xs.iter().filter(|s| **s > 3.0).count() as f64 / xs.len() as f64;
    eprintln!(
        "|d0|/err > 3: prompt {:.4} of {}, from B decays {:.3} of {}",
        tail(&prompt),
        prompt.len(),
        tail(&from_b),
        from_b.len()
    );
    // Prompt tracks: Gaussian significance, 0.27 % beyond 3 sigma.
    assert!(tail(&prompt) < 0.01, "prompt tail {}", tail(&prompt));
    assert!(tail(&from_b) > 0.3, "B-decay tail {}", tail(&from_b));
    assert!(
        from_b.len() > 200 * 4 * 3,
        "{} B-decay tracks",
        from_b.len()
    );
}

#[test]
fn multiplicities_are_in_the_papers_range() {
    for (process, lo, hi) in [
        (Process::Hh4b, 150.0, 350.0),
        (Process::Qcd, 100.0, 350.0),
        (Process::Ttbar, 180.0, 450.0),
    ] {
        let batch = Generator::new(process, 9)
            .generate_batch(0, 300)
            .expect("batch");
        let n: Vec<usize> = f32_lists(&batch, "part_px").iter().map(Vec::len).collect();
        let mean = n.iter().sum::<usize>() as f64 / n.len() as f64;
        let over = n.iter().filter(|k| **k > 256).count() as f64 / n.len() as f64;
        eprintln!("{process}: mean multiplicity {mean:.1}, above 256: {over:.3}");
        assert!(
            (lo..hi).contains(&mean),
            "{process}: mean multiplicity {mean}"
        );
        if process == Process::Hh4b {
            // ParT keeps 256 particles: some hh4b events must exceed that.
            assert!((0.02..0.6).contains(&over), "share above 256: {over}");
        }
    }
}

/// Leading-four "jets" of an event: the particles of each parton summed (a truth-level stand-in
/// for anti-kt), pT > 30 and |eta| < 2.5; passes the 4j trigger (75 / 60 / 45 / 40, HT > 330)?
fn passes_4j(ev: usize, cols: &[Vec<Vec<f32>>; 4], parton: &[Vec<i32>]) -> bool {
    let n_partons = parton[ev].iter().copied().max().unwrap_or(-1) + 1;
    let mut jets: Vec<(f64, f64)> = (0..n_partons)
        .map(|k| {
            let mut s = [0.0f64; 4];
            for i in (0..parton[ev].len()).filter(|i| parton[ev][*i] == k) {
                for (acc, col) in s.iter_mut().zip(cols) {
                    *acc += f64::from(col[ev][i]);
                }
            }
            let pt = s[0].hypot(s[1]);
            (pt, if pt > 0.0 { (s[2] / pt).asinh() } else { 0.0 })
        })
        .filter(|(pt, eta)| *pt > 30.0 && eta.abs() < 2.5)
        .collect();
    jets.sort_by(|a, b| b.0.total_cmp(&a.0));
    let ht: f64 = jets.iter().map(|j| j.0).sum();
    jets.len() >= 4
        && [75.0, 60.0, 45.0, 40.0]
            .iter()
            .zip(&jets)
            .all(|(cut, j)| j.0 > *cut)
        && ht > 330.0
}

#[test]
fn signal_and_qcd_differ_in_trigger_rate_and_b_content() {
    let mut rates = Vec::new();
    for process in [Process::Hh4b, Process::Qcd] {
        let batch = Generator::new(process, 10)
            .generate_batch(0, 1000)
            .expect("batch");
        let cols = ["part_px", "part_py", "part_pz", "part_energy"].map(|c| f32_lists(&batch, c));
        let parton = i32_lists(&batch, "gen_part_parton");
        let pass = (0..batch.num_rows())
            .filter(|ev| passes_4j(*ev, &cols, &parton))
            .count();
        let b = f32_lists(&batch, "gen_bhadron_px")
            .iter()
            .map(Vec::len)
            .sum::<usize>();
        rates.push((pass as f64 / 1000.0, b as f64 / 1000.0));
    }
    let [(hh_rate, hh_b), (qcd_rate, qcd_b)] = [rates[0], rates[1]];
    eprintln!(
        "4j rate: hh4b {hh_rate:.3}, qcd {qcd_rate:.3}; B hadrons: hh4b {hh_b:.2}, qcd {qcd_b:.3}"
    );
    assert!((0.15..0.8).contains(&hh_rate), "hh4b 4j rate {hh_rate}");
    assert!(
        (0.003..0.15).contains(&qcd_rate) && qcd_rate < hh_rate / 3.0,
        "qcd 4j rate {qcd_rate}"
    );
    assert!(
        hh_b > 3.8 && qcd_b < 0.5,
        "B hadrons per event: hh4b {hh_b}, qcd {qcd_b}"
    );
}

#[test]
fn truth_masses_map_to_the_papers_labels() {
    let in_grid = |m: f32| (40.0..=200.0).contains(&m);
    for process in Process::all() {
        let batch = Generator::new(process, 11)
            .generate_batch(0, 200)
            .expect("batch");
        let m1 = f32_column(&batch, "gen_higgs1_mass");
        let m2 = f32_column(&batch, "gen_higgs2_mass");
        let mhh = f32_column(&batch, "gen_dihiggs_mass");
        let index = batch
            .column_by_name("process_index")
            .expect("index")
            .as_primitive::<Int32Type>();
        assert!(index.values().iter().all(|i| *i == process.index()));
        // The paper's training selection `gen_dihiggs_mass > -1` keeps every event.
        assert!(mhh.iter().all(|m| *m > -1.0));
        match process {
            Process::Qcd | Process::Ttbar => assert!(m1.iter().chain(&m2).all(|m| !in_grid(*m))),
            Process::Hh4b => assert!(m1.iter().chain(&m2).all(|m| (m - 125.0).abs() < 0.01)),
            Process::H1h2 => {
                for (a, b) in m1.iter().zip(&m2) {
                    assert!(in_grid(*a) && in_grid(*b));
                    assert!(((a - 40.0) / 5.0 - ((a - 40.0) / 5.0).round()).abs() < 1e-3);
                }
            }
            Process::Zz4b | Process::Zh4b => {
                let near_z = m1.iter().filter(|m| (**m - 91.19).abs() < 5.0).count();
                assert!(near_z > 150, "{process}: {near_z} of 200 near m_Z");
                if process == Process::Zh4b {
                    assert!(m2.iter().all(|m| (m - 125.0).abs() < 0.01));
                }
            }
        }
    }
}
