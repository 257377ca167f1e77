//! configs/part.toml end to end: toy events through the 4j3b trigger, EventFeatures and a ParT
//! ensemble of the three committed toy-trained models; the ntuple holds D, D_QCD and scores.

use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::arrow::datatypes::{Float32Type, Int32Type};
use hh4b_framework::harness::configure;
use hh4b_framework::{EventBatch, Source};
use hh4b_modules::io::ParquetSource;
use std::path::Path;

mod common;

use common::{run_config, shared};

fn read(path: &Path) -> EventBatch {
    let mut source: ParquetSource = configure(&format!("files = ['{}']", path.display())).unwrap();
    let pending = source.next_batch(1 << 20).unwrap().unwrap();
    EventBatch::from_record_batch(&pending.materialize().unwrap())
}

#[test]
fn part_config_writes_discriminants_of_triggered_events() {
    shared("models/sophonak4.onnx");
    let out = run_config("configs/part.toml", &["-s", "source.events=120"]);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("trig_report.json")).unwrap())
            .unwrap();
    let passed = report["paths"][0]["passed"].as_u64().unwrap() as usize;
    let part = &report["paths"][0]["modules"][5];
    assert_eq!(part["label"], "part");
    assert!(passed > 5, "{passed} of 120 toy hh4b events passed 4j3b");
    assert_eq!(
        part["visited"].as_u64().unwrap() as usize,
        passed,
        "ParT ran only on triggered events"
    );
    let ntuple = read(&out.path().join("part.parquet"));
    assert_eq!(ntuple.num_rows(), passed);
    let d = ntuple.primitive::<Float32Type>("part.d").unwrap();
    let d_qcd = ntuple.primitive::<Float32Type>("part.d_qcd").unwrap();
    let d0 = ntuple.primitive::<Float32Type>("part.d_0").unwrap();
    assert!(
        d.iter()
            .chain(d_qcd)
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v))
    );
    // D is the mean of the two models' D; two seeds do not agree to the digit, and on
    // triggered hh4b events the trained ensemble calls most of them signal.
    let d1 = ntuple.primitive::<Float32Type>("part.d_1").unwrap();
    for i in 0..d.len() {
        assert!((d[i] - (d0[i] + d1[i]) / 2.0).abs() < 1e-5);
    }
    assert!(
        d.iter().zip(d0).any(|(a, b)| (a - b).abs() > 1e-4),
        "two different models"
    );
    let mean_d = d.iter().sum::<f32>() / d.len() as f32;
    assert!(mean_d > 0.5, "mean D of triggered hh4b events {mean_d}");
    let scores = ntuple.column("part.scores").unwrap().as_fixed_size_list();
    assert_eq!((scores.value_length(), scores.null_count()), (138, 0));
    let n = ntuple.primitive::<Int32Type>("part.n_particles").unwrap();
    assert!(
        n.iter().all(|&k| k > 100 && k <= 128),
        "real multiplicities up to the config's 128: {n:?}"
    );
}
