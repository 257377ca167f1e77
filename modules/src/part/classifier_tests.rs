//! Unit tests of [`ParTClassifier`] with the committed tiny ParT and the paper's data config.

use super::*;
use crate::part::EventFeatures;
use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::arrow::datatypes::{Float32Type, Int32Type};
use hh4b_framework::harness::{BatchBuilder, configure, produce};
use std::path::Path;

fn tiny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../onnx/tests/fixtures/part/part_tiny.onnx")
}

/// The paper's data config in ../shared (CI has it).
fn paper_config() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/reference/hh4b_138cls_weaver_data_config.yaml");
    assert!(
        p.exists(),
        "{} is needed by these tests (../shared beside the workspace)",
        p.display()
    );
    p
}

fn classifier(models: usize, extra: &str) -> Result<ParTClassifier, Vec<String>> {
    let list: Vec<String> = (0..models)
        .map(|_| format!("'{}'", tiny().display()))
        .collect();
    configure(&format!(
        "models = [{}]\ndata_config = '{}'\nfeatures = 'feat'\n{extra}",
        list.join(", "),
        paper_config().display()
    ))
}

/// Three events (7, 0 and 3 particles) with their EventFeatures products.
fn events() -> EventBatch {
    let px: [&[f32]; 3] = [
        &[10.0, -3.0, 0.5, 2.0, -7.0, 1.0, 4.0],
        &[],
        &[5.0, -5.0, 0.2],
    ];
    let py: [&[f32]; 3] = [
        &[1.0, 4.0, -0.5, 2.0, 1.0, -6.0, 0.3],
        &[],
        &[1.0, 2.0, -0.3],
    ];
    let pz: [&[f32]; 3] = [
        &[20.0, -2.0, 0.1, -9.0, 3.0, 1.0, 0.0],
        &[],
        &[3.0, 0.0, -1.0],
    ];
    let energy: Vec<Vec<f32>> = (0..3)
        .map(|r| {
            (0..px[r].len())
                .map(|i| (px[r][i].powi(2) + py[r][i].powi(2) + pz[r][i].powi(2)).sqrt() + 0.1)
                .collect()
        })
        .collect();
    // One impact parameter and one error per event, repeated for its particles.
    let per_event =
        |v: [f32; 3]| -> Vec<Vec<f32>> { (0..3).map(|r| vec![v[r]; px[r].len()]).collect() };
    let (d0, derr) = (per_event([0.01, 0.0, -0.02]), per_event([0.2, 0.0, 0.3]));
    let pid: [&[i32]; 3] = [&[211, -211, 22, 130, 11, 13, 22], &[], &[211, 22, -11]];
    let charge: [&[i32]; 3] = [&[1, -1, 0, 0, -1, -1, 0], &[], &[1, 0, 1]];
    let raw = BatchBuilder::new(3)
        .list_f32("part_px", &px)
        .list_f32("part_py", &py)
        .list_f32("part_pz", &pz)
        .list_f32("part_energy", &refs(&energy))
        .list_f32("part_d0val", &refs(&d0))
        .list_f32("part_dzval", &refs(&d0))
        .list_f32("part_d0err", &refs(&derr))
        .list_f32("part_dzerr", &refs(&derr))
        .list_i32("part_pid", &pid)
        .list_i32("part_charge", &charge)
        .build();
    let features = produce(&EventFeatures, "feat", &raw).unwrap();
    let mut all = raw;
    for name in features
        .column_names()
        .map(str::to_string)
        .collect::<Vec<_>>()
    {
        all.insert(&name, features.column(&name).unwrap().clone())
            .unwrap();
    }
    all
}

fn refs(v: &[Vec<f32>]) -> Vec<&[f32]> {
    v.iter().map(Vec::as_slice).collect()
}

fn scores(out: &EventBatch, name: &str, row: usize) -> Option<Vec<f32>> {
    let list = out
        .column(&format!("part.{name}"))
        .unwrap()
        .as_fixed_size_list();
    list.is_valid(row).then(|| {
        list.value(row)
            .as_primitive::<Float32Type>()
            .values()
            .to_vec()
    })
}

#[test]
fn ensemble_scores_and_discriminants() {
    let c = classifier(3, "").unwrap();
    let out = produce(&c, "part", &events()).unwrap();
    let s = scores(&out, "scores", 0).unwrap();
    assert_eq!(s.len(), 138);
    assert!((s.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    for k in 0..3 {
        let sk = scores(&out, &format!("scores_{k}"), 0).unwrap();
        assert!(
            sk.iter().zip(&s).all(|(a, b)| (a - b).abs() < 1e-6),
            "three copies of one model agree"
        );
    }
    let d = out.primitive_array::<Float32Type>("part.d").unwrap();
    let d_qcd = out.primitive_array::<Float32Type>("part.d_qcd").unwrap();
    let signal: f32 = s[..136].iter().sum();
    assert!((d.value(0) - signal).abs() < 1e-6);
    assert!((d_qcd.value(0) - signal / (signal + s[136])).abs() < 1e-6);
    let d1 = out.primitive_array::<Float32Type>("part.d_1").unwrap();
    assert!((d1.value(2) - d.value(2)).abs() < 1e-6);
    // The empty event: null everywhere, counted, 0 particles fed.
    assert_eq!(scores(&out, "scores", 1), None);
    assert_eq!(scores(&out, "scores_2", 1), None);
    assert!(d.is_null(1) && d_qcd.is_null(1) && !d.is_null(2));
    assert_eq!(
        out.primitive::<Int32Type>("part.n_particles").unwrap(),
        &[7, 0, 3]
    );
    assert_eq!(c.events_without_particles(), 1);
}

#[test]
fn real_length_and_padded_length_agree_and_truncation_feeds_the_first_particles() {
    let events = events();
    let real = produce(&classifier(1, "").unwrap(), "part", &events).unwrap();
    let padded_c = classifier(1, "real_length = false").unwrap();
    let padded = produce(&padded_c, "part", &events).unwrap();
    assert_eq!(
        padded.primitive::<Int32Type>("part.n_particles").unwrap(),
        &[256, 0, 256]
    );
    for row in [0, 2] {
        let (a, b) = (
            scores(&real, "scores", row).unwrap(),
            scores(&padded, "scores", row).unwrap(),
        );
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        assert!(
            worst < 1e-5,
            "event {row}: the mask hides wrap padding ({worst})"
        );
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_models_and_configs_are_clear_errors() {
    let msg = |r: Result<ParTClassifier, Vec<String>>| r.unwrap_err().join("\n");
    let dir = tempfile::tempdir().unwrap();
    let missing = msg(configure(&format!(
        "models = ['{}/nope.onnx']\ndata_config = '{}'",
        dir.path().display(),
        paper_config().display()
    )));
    assert!(
        missing.contains("nope.onnx") && missing.contains("cannot open"),
        "{missing}"
    );
    let unsupported = write(
        dir.path(),
        "bad.yaml",
        "new_variables:\n  x: np.argsort(part_px)\ninputs: {}\n",
    );
    let m = msg(configure(&format!(
        "models = ['{}']\ndata_config = '{}'",
        tiny().display(),
        unsupported.display()
    )));
    assert!(
        m.contains("new_variable 'x'") && m.contains("np.argsort"),
        "{m}"
    );
    let no_mask = write(
        dir.path(),
        "nomask.yaml",
        "inputs:\n  pf_features:\n    length: 8\n    vars: [a]\n",
    );
    let m = msg(configure(&format!(
        "models = ['{}']\ndata_config = '{}'",
        tiny().display(),
        no_mask.display()
    )));
    assert!(
        m.contains("nomask.yaml") && m.contains("no input 'pf_vectors'"),
        "{m}"
    );
    let narrow = write(
        dir.path(),
        "narrow.yaml",
        "inputs:\n  pf_features:\n    length: 8\n    vars: [a]\n  pf_vectors:\n    length: 8\n    vars: [a, b, c, d]\n  pf_mask:\n    length: 8\n    vars: [m]\n",
    );
    let m = msg(configure(&format!(
        "models = ['{}']\ndata_config = '{}'",
        tiny().display(),
        narrow.display()
    )));
    assert!(
        m.contains("part_tiny.onnx") && m.contains("pf_features [N, 19, P]"),
        "{m}"
    );
    let m = msg(classifier(1, "classes = 10\nsignal_classes = 8"));
    assert!(
        m.contains("gives 138 outputs per event, expected classes = 10"),
        "{m}"
    );
}

#[test]
fn missing_columns_and_nan_inputs_name_the_culprit() {
    let c = classifier(1, "").unwrap();
    let err = produce(
        &c,
        "part",
        &BatchBuilder::new(1).list_f32("part_px", &[&[1.0]]).build(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("is not in the batch") || err.contains("neither a new_variable"),
        "{err}"
    );
    // A negative energy in event 2: log(E) is NaN.
    let energy = BatchBuilder::new(3)
        .list_f32("e", &[&[1.0; 7], &[], &[1.0, -2.0, 1.0]])
        .build();
    let events = replace(events(), "part_energy", energy.column("e").unwrap().clone());
    let err = produce(&c, "part", &events).unwrap_err();
    assert_eq!(err.row(), Some(2));
    assert!(
        err.to_string().contains(
            "variable 'part_e_log' of input 'pf_features' is NaN for particle 1 of event 2"
        ),
        "{err}"
    );
}

/// `events` with column `name` replaced by `array`.
fn replace(events: EventBatch, name: &str, array: ArrayRef) -> EventBatch {
    let mut out = EventBatch::with_rows(events.num_rows());
    for n in events.column_names() {
        let column = if n == name {
            array.clone()
        } else {
            events.column(n).unwrap().clone()
        };
        out.insert(n, column).unwrap();
    }
    out
}
