//! The models committed under models/ (made by training/, see models/README.md): each loads,
//! has the input/output contract its module expects, and gives probabilities.

use hh4b_framework::harness::{configure, refused};
use hh4b_modules::btag::SophonAK4;
use hh4b_modules::part::ParTClassifier;
use hh4b_onnx::OnnxModel;
use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(name)
}

const PART_MODELS: [&str; 2] = ["part_toy_seed1.onnx", "part_toy_seed2.onnx"];

/// Runs `m` on a batch of two events of `p` particles with smooth, non-trivial inputs and
/// returns the output rows.
fn run_on_smooth_inputs(m: &OnnxModel, p: usize) -> Vec<Vec<f32>> {
    let data = m
        .inputs()
        .iter()
        .map(|input| {
            let len = 2 * input.channels * p;
            if input.name.contains("mask") {
                vec![1.0; len]
            } else {
                (0..len).map(|i| ((i as f32) * 0.37).sin()).collect()
            }
        })
        .collect();
    m.run(2, p, data).unwrap()
}

fn assert_probabilities(rows: &[Vec<f32>], classes: usize) {
    for row in rows {
        assert_eq!(row.len(), classes);
        assert!(row.iter().all(|x| x.is_finite() && *x >= 0.0));
        let sum: f32 = row.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4, "softmax sums to {sum}");
    }
}

#[test]
fn each_part_model_has_the_papers_contract() {
    for name in PART_MODELS {
        let m = OnnxModel::load(&model(name)).unwrap();
        m.expect_inputs(&[("pf_features", 19), ("pf_vectors", 4), ("pf_mask", 1)])
            .unwrap();
        assert_probabilities(&run_on_smooth_inputs(&m, 40), 138);
    }
}

#[test]
fn the_part_ensemble_configures_with_the_committed_data_config() {
    let models: Vec<String> = PART_MODELS
        .iter()
        .map(|n| format!("'{}'", model(n).display()))
        .collect();
    let config = model("part_toy_data_config.yaml");
    let _: ParTClassifier = configure(&format!(
        "models = [{}]\ndata_config = '{}'",
        models.join(", "),
        config.display()
    ))
    .unwrap();
    // The b-tagger is not an event classifier: its inputs do not match the data config.
    let e = refused::<ParTClassifier>(&format!(
        "models = ['{}']\ndata_config = '{}'",
        model("btag_toy.onnx").display(),
        config.display()
    ));
    assert!(e[0].contains("btag_toy.onnx"), "{e:?}");
}

#[test]
fn the_btagger_has_sophon_ak4s_contract() {
    let m = OnnxModel::load(&model("btag_toy.onnx")).unwrap();
    m.expect_inputs(&[("pf_features", 17), ("pf_vectors", 4), ("pf_mask", 1)])
        .unwrap();
    assert_probabilities(&run_on_smooth_inputs(&m, 30), 32);
    let _: SophonAK4 = configure(&format!(
        "jets = 'ak4'\nmodel = '{}'",
        model("btag_toy.onnx").display()
    ))
    .unwrap();
}
