//! ParT models through our loader and runner against onnxruntime on fixed inputs, one event at
//! a time and in zero-padded batches: the tiny fixture (`tests/fixtures/part/reference.json`,
//! made by `training/part_parity.py` from the model that `training/export_part.py --tiny`
//! exports) and the committed toy model (`models/part_toy_seed1.onnx`,
//! `tests/fixtures/part/reference_toy_seed1.json`, made by `training/part_parity.py` too).

use hh4b_onnx::{Batching, OnnxModel, Pass, SequenceItem, run_items};
use std::path::PathBuf;

const TOLERANCE: f32 = 1e-4;

struct Reference {
    items: Vec<SequenceItem>,
    softmax: Vec<Vec<f32>>,
}

fn committed_model(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(name)
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/part")
        .join(name)
}

fn reference(name: &str) -> Reference {
    let text = std::fs::read_to_string(fixture(name)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let floats = |v: &serde_json::Value| -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect()
    };
    let mut items = Vec::new();
    let mut softmax = Vec::new();
    for e in json["events"].as_array().unwrap() {
        let inputs = ["pf_features", "pf_vectors", "pf_mask"]
            .map(|k| floats(&e[k]))
            .to_vec();
        items.push(SequenceItem {
            len: e["len"].as_u64().unwrap() as usize,
            inputs,
        });
        softmax.push(floats(&e["softmax"]));
    }
    Reference { items, softmax }
}

fn worst(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn tiny_part_matches_onnxruntime_one_event_at_a_time() {
    let model = OnnxModel::load(&fixture("part_tiny.onnx")).unwrap();
    assert_eq!(
        model.folded_ifs().len(),
        1,
        "the exporter's class-token If is folded"
    );
    assert_eq!(
        model.rewritten(Pass::FastScatter),
        2,
        "the pair embedding's two ScatterNDs run fast"
    );
    assert_eq!(
        model.rewritten(Pass::PointwiseMlp),
        1,
        "the pair embedding's MLP runs as one fused operator"
    );
    assert_eq!(
        model.rewritten(Pass::BiasSoftmax),
        3,
        "both particle blocks and the class block add their attention bias inside the softmax"
    );
    assert_eq!(
        model.rewritten(Pass::BiasAttention),
        3,
        "the three blocks run their attention one head at a time"
    );
    assert_eq!(
        model.rewritten(Pass::TriangleIndices),
        1,
        "the pair embedding's pair indices are written out, not searched for"
    );
    assert_matches_one_at_a_time(&model, &reference("reference.json"));
}

fn assert_matches_one_at_a_time(model: &OnnxModel, r: &Reference) {
    for (item, expected) in r.items.iter().zip(&r.softmax) {
        let out = model.run(1, item.len, item.inputs.clone()).unwrap();
        let w = worst(&out[0], expected);
        assert!(
            w < TOLERANCE,
            "{} particles: worst difference {w}",
            item.len
        );
    }
}

#[test]
fn tiny_part_matches_onnxruntime_in_padded_batches() {
    let model = OnnxModel::load(&fixture("part_tiny.onnx")).unwrap();
    assert_matches_in_padded_batches(&model, &reference("reference.json"));
}

fn assert_matches_in_padded_batches(model: &OnnxModel, r: &Reference) {
    // Batches of 3 mix lengths 1..40: every event but the longest is zero-padded, mask 0.
    let out = run_items(model, &r.items, Batching { max_batch: 3 }).unwrap();
    for ((item, got), expected) in r.items.iter().zip(&out).zip(&r.softmax) {
        let w = worst(got, expected);
        assert!(
            w < TOLERANCE,
            "{} particles in a padded batch: worst difference {w}",
            item.len
        );
    }
}

/// The committed toy model, trained weights rather than random ones, through the same loader,
/// rewrites and runner as the ParTClassifier module. The fixture holds the model's CRC-32: a
/// retrained model needs `training/part_parity.py models/part_toy_seed1.onnx --out
/// onnx/tests/fixtures/part/reference_toy_seed1.json`.
#[test]
fn the_committed_toy_model_matches_onnxruntime() {
    let path = committed_model("part_toy_seed1.onnx");
    let text = std::fs::read_to_string(fixture("reference_toy_seed1.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(
        json["model_crc32"].as_u64(),
        Some(u64::from(crc32fast::hash(&bytes))),
        "models/part_toy_seed1.onnx changed: regenerate its reference with training/part_parity.py"
    );
    let model = OnnxModel::load(&path).unwrap();
    let r = reference("reference_toy_seed1.json");
    assert_matches_one_at_a_time(&model, &r);
    assert_matches_in_padded_batches(&model, &r);
}
