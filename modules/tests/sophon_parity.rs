//! SophonAK4 through our runner against onnxruntime, on the committed reference jets
//! (`tests/fixtures/sophon/reference.json`, made by `scripts/sophon_reference.py`).

#[path = "../../onnx/tests/common/mod.rs"]
mod common;
#[path = "common/sophon_jets.rs"]
mod sophon_jets;

use common::shared_model;
use hh4b_framework::arrow::array::{Array, FixedSizeListArray, Float32Array, ListArray};
use hh4b_framework::arrow::datatypes::Float32Type;
use hh4b_framework::harness::{configure, produce};
use hh4b_framework::{EventBatch, Producer};
use hh4b_modules::btag::features::{ConstituentOrder, JetAxis, jet_inputs, ordered_constituents};
use hh4b_modules::btag::{SophonAK4, flavour_scores};
use sophon_jets::{ReferenceJet, events, read_jets};
use std::path::PathBuf;

fn reference() -> Vec<ReferenceJet> {
    read_jets(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/sophon/reference.json"),
    )
}

fn tagger(extra: &str) -> SophonAK4 {
    let model = shared_model("sophonak4.onnx");
    let params = format!("jets = 'ak4'\nmodel = '{}'\n{extra}", model.display());
    configure::<SophonAK4>(&params).unwrap_or_else(|e| panic!("{e:?}"))
}

/// The `probs` product flattened: 32 values per jet, jets in event order.
fn flat_probs(out: &EventBatch) -> Vec<f32> {
    let list = out.column("btag.probs").unwrap();
    let list = list.as_any().downcast_ref::<ListArray>().unwrap();
    let fixed = list
        .values()
        .as_any()
        .downcast_ref::<FixedSizeListArray>()
        .unwrap();
    let values = fixed
        .values()
        .as_any()
        .downcast_ref::<Float32Array>()
        .unwrap();
    values.values().to_vec()
}

fn flat_scores(out: &EventBatch, name: &str) -> Vec<f32> {
    let j = out.jagged::<Float32Type>(&format!("btag.{name}")).unwrap();
    j.iter().flatten().copied().collect()
}

#[test]
fn features_match_the_reference_script() {
    let jets = reference();
    let mut worst = 0.0f32;
    for (n, j) in jets.iter().enumerate() {
        let parts = j.particles();
        let all: Vec<usize> = (0..parts.len()).collect();
        let order = ordered_constituents(&parts, &all, 128, ConstituentOrder::Pt);
        assert_eq!(order, j.order, "jet {n}: constituent order");
        let axis = JetAxis {
            pt: j.jet.pt,
            eta: j.jet.eta,
            phi: j.jet.phi,
            energy: j.jet.energy,
        };
        let item = jet_inputs(&parts, &axis, &order).unwrap();
        for (which, reference) in [(0usize, &j.features), (1, &j.vectors)] {
            for (c, row) in reference.iter().enumerate() {
                for (p, want) in row.iter().enumerate() {
                    let got = item.inputs[which][c * item.len + p];
                    let d = (got - want).abs();
                    worst = worst.max(d);
                    assert!(
                        d <= 1e-5 * want.abs().max(1.0),
                        "jet {n} input {which} channel {c} particle {p}: {got} vs {want}"
                    );
                }
            }
        }
    }
    eprintln!("features: max abs diff {worst:e}");
}

#[test]
fn scores_match_onnxruntime() {
    let jets = reference();
    let batch = events(&jets, 4);
    let t = tagger("write_probs = true");
    let out = produce(&t, "btag", &batch).unwrap();
    let probs = flat_probs(&out);
    let want: Vec<f32> = jets.iter().flat_map(|j| j.probs.iter().copied()).collect();
    assert_eq!(probs.len(), want.len());
    let worst = probs
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    eprintln!(
        "SophonAK4 vs onnxruntime over {} jets: max abs diff {worst:e}",
        jets.len()
    );
    assert!(worst < 1e-4, "max abs diff {worst}");
    let b = flat_scores(&out, "prob_b");
    let l = flat_scores(&out, "prob_l");
    for (k, j) in jets.iter().enumerate() {
        let s = flavour_scores(&j.probs);
        assert!(
            (b[k] - s[0]).abs() < 1e-4 && (l[k] - s[2]).abs() < 1e-4,
            "jet {k}"
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let jets = reference();
    let batch = events(&jets, 3);
    let t = tagger("write_probs = true\nitems_per_call = 5");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| flat_probs(&produce(&t, "btag", &batch).unwrap()))
    };
    let one = run(1);
    assert_eq!(one, run(2), "1 and 2 threads differ");
}

#[test]
fn only_the_leading_selected_jets_are_tagged() {
    let jets = reference();
    let batch = events(&jets[..8], 8);
    let t = tagger("leading = 2\npt_min = 40.0\nabs_eta_max = 2.0");
    let out = produce(&t, "btag", &batch).unwrap();
    let b = flat_scores(&out, "prob_b");
    let mut chosen: Vec<usize> = (0..8)
        .filter(|&k| jets[k].jet.pt > 40.0 && jets[k].jet.eta.abs() < 2.0)
        .collect();
    chosen.sort_by(|&x, &y| jets[y].jet.pt.total_cmp(&jets[x].jet.pt));
    chosen.truncate(2);
    assert_eq!(
        chosen.len(),
        2,
        "the fixture has two such jets among the first eight"
    );
    for k in 0..8 {
        if chosen.contains(&k) {
            assert!(
                (b[k] - flavour_scores(&jets[k].probs)[0]).abs() < 1e-4,
                "jet {k}"
            );
        } else {
            assert_eq!(b[k], -1.0, "jet {k} is not evaluated");
        }
    }
    assert_eq!(t.produces().len(), 3, "no probs unless asked");
}

#[test]
fn bad_constituent_indices_name_the_jet_and_event() {
    let jets = reference();
    let mut batch = events(&jets[..2], 2);
    let n: usize = jets[..2].iter().map(|j| j.part_px.len()).sum();
    let mut b =
        hh4b_framework::JaggedBuilder::<hh4b_framework::arrow::datatypes::Int32Type>::default();
    let mut idx: Vec<i32> = (0..n as i32).collect();
    idx[n - 1] = n as i32 + 7;
    b.push_event(&idx);
    batch.insert("ak4.constituents", b.finish()).unwrap();
    let err = produce(&tagger(""), "btag", &batch).unwrap_err();
    assert_eq!(err.row(), Some(0));
    assert!(
        err.to_string().contains("jet 1 of 'ak4' has constituent"),
        "{err}"
    );
}

#[test]
fn a_missing_model_is_a_build_error_naming_the_file() {
    let err = configure::<SophonAK4>("jets = 'ak4'\nmodel = 'no/such/sophon.onnx'").unwrap_err();
    assert!(err[0].contains("no/such/sophon.onnx"), "{err:?}");
    let err = configure::<SophonAK4>("jets = 'ak4'\nitems_per_call = 0").unwrap_err();
    assert!(err[0].contains("items_per_call"), "{err:?}");
    let err = configure::<SophonAK4>("jets = 'ak4'\nbatch_size = 8").unwrap_err();
    assert!(
        err[0].contains("batch_size is now items_per_call"),
        "{err:?}"
    );
}
