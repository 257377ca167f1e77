use super::*;
use crate::io::root_source::tests::{drain, fixture};
use hh4b_framework::arrow::array::{Array, AsArray, RecordBatch};
use hh4b_framework::arrow::compute::cast;
use hh4b_framework::arrow::datatypes::{DataType, Float64Type};
use hh4b_framework::harness::configure;
use std::path::PathBuf;

/// The Delphes example in `../shared` (CI has it).
fn delphes() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/delphes/events_delphes_higgs2p_example.root");
    assert!(
        path.exists(),
        "{} is needed by these tests (../shared beside the workspace)",
        path.display()
    );
    path
}

/// The source on `files`, the process index counted from each event's record, the
/// candidates labelled by the stored AK8 jets.
fn source(files: &str) -> Result<DelphesSource, Vec<String>> {
    configure::<DelphesSource>(&format!(
        "files = [{files}]\nprocess = 'higgs2p'\nfat_jets = 'JetPUPPIAK8'"
    ))
}

/// Each event's values of a column as f64.
fn events(column: &dyn Array) -> Vec<Vec<f64>> {
    let f64s = |a: &dyn Array| {
        cast(a, &DataType::Float64)
            .unwrap()
            .as_primitive::<Float64Type>()
            .values()
            .to_vec()
    };
    match column.as_list_opt::<i32>() {
        Some(l) => (0..l.len()).map(|i| f64s(l.value(i).as_ref())).collect(),
        None => f64s(column).into_iter().map(|v| vec![v]).collect(),
    }
}

/// Equal at float precision: what storing the f64 value as an f32 leaves (and 1e-6 near 0).
fn close(mine: f64, want: f64) -> bool {
    (mine - want).abs() <= 1.2e-7 * want.abs() + 1e-6
}

fn read_all() -> RecordBatch {
    let mut s = source(&format!("{:?}", delphes())).unwrap();
    assert_eq!(s.total_events(), Some(10));
    drain(&mut s, 4)
}

#[test]
fn the_ntuple_columns_equal_an_independent_computation() {
    let text = std::fs::read_to_string(format!(
        "{}/tests/fixtures/delphes/ntuple_reference.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let expected: serde_json::Value = serde_json::from_str(&text).unwrap();
    let batch = read_all();
    let columns = expected["columns"].as_object().unwrap();
    assert!(columns.len() > 40, "{} columns", columns.len());
    for (name, want) in columns {
        let got = events(batch.column_by_name(name).unwrap().as_ref());
        let lengths: Vec<u64> = got.iter().map(|e| e.len() as u64).collect();
        let want_lengths: Vec<u64> = want["lengths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(lengths, want_lengths, "{name}: values per event");
        for (e, values) in want["events"].as_array().unwrap().iter().enumerate() {
            for (k, v) in values.as_array().unwrap().iter().enumerate() {
                let (mine, v) = (got[e][k], v.as_f64().unwrap());
                assert!(
                    close(mine, v),
                    "{name}: event {e} value {k}: {mine}, expected {v}"
                );
            }
        }
        for (e, sum) in want["sums"].as_array().unwrap().iter().enumerate() {
            let mine: f64 = got[e].iter().sum();
            let scale: f64 = got[e].iter().map(|v| v.abs()).sum();
            let sum = sum.as_f64().unwrap();
            assert!(
                (mine - sum).abs() <= 1.2e-7 * scale + 1e-5,
                "{name}: event {e} sums to {mine}, expected {sum}"
            );
        }
    }
}

#[test]
fn the_truth_bosons_and_the_sample_are_found() {
    let batch = read_all();
    let value = |name: &str| events(batch.column_by_name(name).unwrap().as_ref());
    for m in value("gen_higgs1_mass")
        .iter()
        .chain(&value("gen_higgs2_mass"))
    {
        assert_eq!(m[0], 95.0, "this sample's bosons are generated at 95 GeV");
    }
    assert!(value("gen_dihiggs_mass").iter().all(|m| m[0] > 1000.0));
    let from_hh: f64 = value("gen_bhadron_fromhh").iter().flatten().sum();
    assert!(from_hh >= 4.0, "b hadrons from the bosons: {from_hh}");
    // Two Higgs bosons in every event's record: HH, counted as the ntupler counts.
    assert!(value("process_index").iter().all(|i| i[0] == 100.0));
    let genpart = value("genpart_pid");
    assert!(
        genpart
            .iter()
            .all(|pids| pids.iter().filter(|p| **p == 25.0).count() == 2)
    );
    assert_eq!(
        batch
            .column_by_name("process")
            .unwrap()
            .as_string::<i32>()
            .value(9),
        "higgs2p"
    );
    let numbers: Vec<f64> = value("event").into_iter().flatten().collect();
    assert_eq!(numbers.len(), 10);
    assert!(numbers.windows(2).all(|w| w[0] < w[1]), "{numbers:?}");
}

#[test]
fn candidates_are_labelled_by_the_stored_jets_that_hold_them() {
    let batch = read_all();
    let value = |name: &str| events(batch.column_by_name(name).unwrap().as_ref());
    let (labels, pts) = (value("part_fjlabel"), value("part_pt"));
    for (e, (labels, pts)) in labels.iter().zip(&pts).enumerate() {
        assert_eq!(labels.len(), pts.len(), "event {e}: a label per candidate");
        assert!(labels.iter().all(|&l| l >= -1.0), "event {e}");
    }
    // The leading stored fat jet holds candidates in every event of this boosted sample,
    // and not every candidate is in a fat jet.
    assert!(labels.iter().all(|l| l.contains(&0.0)), "{labels:?}");
    assert!(labels.iter().flatten().any(|&l| l == -1.0));
    // Only the collections asked for are read and labelled.
    let plain = configure::<DelphesSource>(&format!("files = [{:?}]\nprocess = 'x'", delphes()));
    let schema = plain.unwrap().schema();
    assert!(schema.column_with_name("part_fjlabel").is_none());
    assert!(schema.column_with_name("part_label").is_none());
    let e = configure::<DelphesSource>(&format!(
        "files = [{:?}]\nprocess = 'x'\njets = 'JetPUPPI'",
        delphes()
    ))
    .err()
    .unwrap()
    .join("\n");
    assert!(e.contains("no branch 'JetPUPPI.Constituents'"), "{e}");
}

#[test]
fn a_sample_can_set_its_own_process_index() {
    let mut s = configure::<DelphesSource>(&format!(
        "files = [{:?}]\nprocess = 'ttbar'\nprocess_index = 4",
        delphes()
    ))
    .unwrap();
    let batch = drain(&mut s, 4);
    let value = events(batch.column_by_name("process_index").unwrap().as_ref());
    assert_eq!(value, vec![vec![4.0]; 10]);
}

#[test]
fn a_missing_collection_or_a_truncated_file_names_file_and_branch() {
    let ntuple = fixture("ntuple_uproot.root");
    let e = source(&format!("'{ntuple}'")).err().unwrap().join("\n");
    assert!(e.contains("no tree 'Delphes'"), "{e}");
    let e = configure::<DelphesSource>(&format!(
        "files = ['{ntuple}']\ntree = 'tree'\nprocess = 'x'\nprocess_index = 0"
    ))
    .err()
    .unwrap()
    .join("\n");
    assert!(
        e.contains("ntuple_uproot.root: tree 'tree' has no branch 'Event.Number'"),
        "{e}"
    );
    let bytes = std::fs::read(delphes()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.root");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = source(&format!("{cut:?}")).err().unwrap().join("\n");
    assert!(e.contains("cut.root") && e.contains("truncated"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn the_candidates_of_the_leading_fat_jets_come_from_the_truth_bosons() {
    let batch = read_all();
    let value = |name: &str| events(batch.column_by_name(name).unwrap().as_ref());
    let (bosons, labels) = (value("gen_part_boson"), value("part_fjlabel"));
    let in_jet0: Vec<f64> = bosons
        .iter()
        .flatten()
        .zip(labels.iter().flatten())
        .filter(|(_, l)| **l == 0.0)
        .map(|(b, _)| *b)
        .collect();
    let from_one = in_jet0.iter().filter(|&&b| b == 1.0 || b == 2.0).count();
    // 228 of the 269 candidates of this boosted sample's leading fat jets.
    assert!(
        from_one * 4 > in_jet0.len() * 3,
        "{from_one} of {}",
        in_jet0.len()
    );
    assert!(
        bosons
            .iter()
            .flatten()
            .all(|b| [0.0, 1.0, 2.0, 3.0].contains(b))
    );
}

#[test]
fn the_ghost_matched_flavours_equal_fastjets() {
    // The example has no AK4 jets, so its AK8 jets stand in as `jets`: the ntupler's matching
    // (anti-kt 0.4 over their constituents and the ghosts, dR < 0.2) is the same on any jets.
    let text = std::fs::read_to_string(format!(
        "{}/tests/fixtures/delphes/ghost_reference.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let want: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut s = configure::<DelphesSource>(&format!(
        "files = [{:?}]\nprocess = 'higgs2p'\njets = 'JetPUPPIAK8'",
        delphes()
    ))
    .unwrap();
    let batch = drain(&mut s, 4);
    for (column, key) in [
        ("jet_hadronFlavor", "hadron_flavour"),
        ("jet_partonFlavor", "parton_flavour"),
    ] {
        let mine = events(batch.column_by_name(column).unwrap().as_ref());
        let want: Vec<Vec<f64>> = serde_json::from_value(want[key].clone()).unwrap();
        assert_eq!(mine, want, "{column}");
    }
    // The fixture is no trivial one: b, c and light jets, and pair, single and no parton labels.
    let parton: Vec<Vec<i32>> = serde_json::from_value(want["parton_flavour"].clone()).unwrap();
    let parton: Vec<i32> = parton.concat();
    for code in [-1, 16, 17, 18, 22, 25] {
        assert!(parton.contains(&code), "{code}: {parton:?}");
    }
}

#[test]
fn each_stored_jet_lists_the_kept_candidates_it_holds() {
    let batch = read_all();
    let jets = batch.column_by_name("fj_candidates").unwrap();
    let jets = hh4b_framework::Nested::new::<hh4b_framework::arrow::datatypes::Int32Type>(
        "fj_candidates",
        jets.as_ref(),
    )
    .unwrap();
    let labels = events(batch.column_by_name("part_fjlabel").unwrap().as_ref());
    let counts = events(batch.column_by_name("fj_nparticles").unwrap().as_ref());
    let mut listed = 0;
    for (e, labels) in labels.iter().enumerate() {
        let in_jets: Vec<&[i32]> = jets.objects(e).collect();
        assert_eq!(in_jets.len(), counts[e].len(), "event {e}: a list per jet");
        for (j, parts) in in_jets.iter().enumerate() {
            // A candidate's label is the last jet holding it, so never an earlier one.
            assert!(
                parts.iter().all(|&k| labels[k as usize] >= j as f64),
                "event {e}"
            );
            assert!(parts.len() as f64 <= counts[e][j], "event {e} jet {j}");
            listed += parts.len();
        }
        // And every labelled candidate is in its jet's list.
        for (k, &l) in labels.iter().enumerate() {
            assert!(
                l < 0.0 || in_jets[l as usize].contains(&(k as i32)),
                "event {e}"
            );
        }
    }
    assert!(listed > 500, "{listed}");
}

/// The example read with its AK8 jets standing in for AK4 ones (it has none), and those
/// stored jets as NtupleJets makes them (label "stored", constituents from jet_candidates).
fn stored_jets_batch() -> hh4b_framework::EventBatch {
    use crate::jets::NtupleJets;
    use hh4b_framework::harness::produce;
    let mut s = configure::<DelphesSource>(&format!(
        "files = [{:?}]\nprocess = 'higgs2p'\njets = 'JetPUPPIAK8'",
        delphes()
    ))
    .unwrap();
    let mut batch = hh4b_framework::EventBatch::from_record_batch(&drain(&mut s, 4));
    let stored: NtupleJets = configure("constituents = 'jet_candidates'\nproducts = {}").unwrap();
    let jets = produce(&stored, "stored", &batch).unwrap();
    for name in jets.column_names() {
        let column = jets.column(name).unwrap().clone();
        batch.insert(name, column).unwrap();
    }
    batch
}

/// Each event's stored jets by decreasing pT, as indices into the branch order (NtupleJets
/// orders its jets by pT; the fixtures keep the branch order).
fn branch_order_by_pt(batch: &hh4b_framework::EventBatch) -> Vec<Vec<usize>> {
    use hh4b_framework::arrow::datatypes::Float32Type;
    let pts = batch.jagged::<Float32Type>("jet_pt").unwrap();
    (0..batch.num_rows())
        .map(|row| {
            let pt = pts.event(row);
            let mut order: Vec<usize> = (0..pt.len()).collect();
            order.sort_by(|&a, &b| pt[b].total_cmp(&pt[a]));
            order
        })
        .collect()
}

/// onnxruntime's scores (b, c, light) of each stored jet, in branch order, from the fixture of
/// `modules/scripts/delphes_sophon_reference.py`; `key` picks the constituents fed.
fn reference_scores(key: &str) -> Vec<Vec<[f64; 3]>> {
    let text = std::fs::read_to_string(format!(
        "{}/tests/fixtures/delphes/sophon_reference.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let want: serde_json::Value = serde_json::from_str(&text).unwrap();
    serde_json::from_value(want[key].clone()).unwrap()
}

/// SophonAK4 (the published model) on the stored jets, as `sophon.prob_*` beside `batch`.
fn tag_stored_jets(
    batch: &hh4b_framework::EventBatch,
    label: &str,
    max_constituents: usize,
    order: &str,
) -> hh4b_framework::EventBatch {
    use crate::btag::SophonAK4;
    use hh4b_framework::harness::produce;
    let model =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/models/sophonak4.onnx");
    let tagger: SophonAK4 = configure(&format!(
        "jets = 'stored'\nmodel = {model:?}\nconstituent_order = '{order}'\nmax_constituents = {max_constituents}"
    ))
    .unwrap();
    produce(&tagger, label, batch).unwrap()
}

#[test]
fn sophon_on_the_stored_jets_equals_onnxruntime_on_the_ntuplers_inputs() {
    let batch = stored_jets_batch();
    let by_pt = branch_order_by_pt(&batch);
    let scores = |max: usize, order: &str| {
        let out = tag_stored_jets(&batch, "sophon", max, order);
        ["prob_b", "prob_c", "prob_l"]
            .map(|p| events(out.column(&format!("sophon.{p}")).unwrap().as_ref()))
    };
    let mut worst = 0f64;
    for (max, key) in [(128, "prob_bcl"), (16, "prob_bcl_first16")] {
        let want = reference_scores(key);
        let mine = scores(max, "stored");
        for (row, want) in want.iter().enumerate() {
            for (k, &j) in by_pt[row].iter().enumerate() {
                for (c, column) in mine.iter().enumerate() {
                    worst = worst.max((column[row][k] - want[j][c]).abs());
                }
            }
        }
        assert!(worst < 1e-5, "{key}: worst difference {worst}");
    }
    // At 16 constituents the order matters: the hardest 16 give other scores.
    let hardest = scores(16, "pt");
    let first = scores(16, "stored");
    let moved = hardest[0]
        .iter()
        .flatten()
        .zip(first[0].iter().flatten())
        .filter(|(a, b)| (*a - *b).abs() > 1e-3)
        .count();
    assert!(moved > 3, "{moved}");
}

/// The ntupler's pass_* flags come from its stored jets and their scores: the config of
/// README.md "Real inputs" (FourJet and BTagCount on `stored`, scored by `stored_sophon`)
/// decides each event as the thresholds say on the branch values and onnxruntime's scores.
#[test]
fn the_triggers_run_on_the_stored_jets_and_their_scores() {
    use crate::trigger::{BTagCount, FourJet};
    use hh4b_framework::arrow::datatypes::Float32Type;
    use hh4b_framework::harness::filter;
    let mut batch = stored_jets_batch();
    let tags = tag_stored_jets(&batch, "stored_sophon", 128, "stored");
    let prob_b = tags.column("stored_sophon.prob_b").unwrap().clone();
    batch.insert("stored_sophon.prob_b", prob_b).unwrap();
    // Thresholds for this boosted sample's two TeV-scale jets, so that both outcomes occur.
    let four_jet: FourJet =
        configure("jets = 'stored'\nleading_pt_min = [1500.0, 1300.0]\nht_min = 3000.0").unwrap();
    let two_b: BTagCount = configure(
        "jets = 'stored'\nscore = 'stored_sophon.prob_b'\nn_leading = 2\nmin_count = 1\nscore_min = 0.05",
    )
    .unwrap();
    let (passed_jets, passed_tags) = (
        filter(&four_jet, &batch).unwrap(),
        filter(&two_b, &batch).unwrap(),
    );
    // The same decisions from the branches (pT > 30 GeV, |eta| < 2.5) and the reference scores.
    let (pts, etas) = (
        batch.jagged::<Float32Type>("jet_pt").unwrap(),
        batch.jagged::<Float32Type>("jet_eta").unwrap(),
    );
    let want_b = reference_scores("prob_bcl");
    for (row, order) in branch_order_by_pt(&batch).iter().enumerate() {
        let (pt, eta) = (pts.event(row), etas.event(row));
        let selected: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&j| pt[j] > 30.0 && eta[j].abs() < 2.5)
            .collect();
        let ht: f64 = selected.iter().map(|&j| pt[j] as f64).sum();
        let jets = selected.len() >= 2 && pt[selected[0]] > 1500.0 && pt[selected[1]] > 1300.0;
        let tagged = selected
            .iter()
            .take(2)
            .filter(|&&j| want_b[row][j][0] > 0.05);
        assert_eq!(passed_jets[row], jets && ht > 3000.0, "event {row}");
        assert_eq!(passed_tags[row], tagged.count() >= 1, "event {row}");
    }
    for decisions in [&passed_jets, &passed_tags] {
        assert!(
            decisions.contains(&true) && decisions.contains(&false),
            "{decisions:?}"
        );
    }
}
