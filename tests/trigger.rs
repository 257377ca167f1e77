//! configs/trigger.toml end to end: clustering, SophonAK4 (the published model from ../shared),
//! the 4j / 4j3b / 4j2b / boosted paths and their union.

mod common;

use common::shared;
use std::process::Command;

#[test]
fn trigger_config_reports_a_consistent_cut_flow() {
    let root = env!("CARGO_MANIFEST_DIR");
    shared("models/sophonak4.onnx");
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hh4b"))
        .args([
            "run",
            "configs/trigger.toml",
            "--quiet",
            "-s",
            "source.events=300",
            "--out",
        ])
        .arg(out.path())
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("trig_report.json")).unwrap())
            .unwrap();
    let passed = |name: &str| {
        report["paths"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["passed"]
            .as_u64()
            .unwrap()
    };
    let (four_jet, three_b, two_b) = (passed("p4j"), passed("p4j3b"), passed("p4j2b"));
    assert!(four_jet > 20, "4j passed {four_jet} of 300 hh4b events");
    assert!(three_b <= four_jet && two_b <= four_jet);
    assert!(
        three_b > four_jet / 2,
        "b-tagging keeps most hh4b events: {three_b} of {four_jet}"
    );
    let union = report["end_modules"][0]["events"].as_u64().unwrap();
    assert!(
        union >= three_b.max(two_b) && union <= three_b + two_b,
        "union {union}"
    );
    // The tagger ran only on events that passed 4j.
    let sophon = &report["paths"][2]["modules"][2];
    assert_eq!(sophon["label"], "sophon");
    assert_eq!(sophon["visited"].as_u64().unwrap(), four_jet);
}
