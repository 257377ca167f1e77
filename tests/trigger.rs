//! configs/trigger.toml end to end: clustering, SophonAK4 (the published model from ../shared),
//! the 4j / 4j3b / 4j2b / boosted paths and their union.

mod common;

use common::{run_config, shared};

#[test]
fn trigger_config_reports_a_consistent_cut_flow() {
    shared("models/sophonak4.onnx");
    let out = run_config("configs/trigger.toml", &["-s", "source.events=300"]);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("trig_report.json")).unwrap())
            .unwrap();
    let passed = |name: &str| path(&report, name)["passed"].as_u64().unwrap();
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

/// The TrigReport entry of the path `name`.
fn path<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["paths"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no path '{name}' in the TrigReport"))
}

/// The first result row of `sql` over the Parquet file `ntuple` (table `events`), as fields.
fn query_row(ntuple: &std::path::Path, sql: &str) -> Vec<String> {
    let o = common::hh4b(&[
        "yields",
        ntuple.to_str().unwrap(),
        "--format",
        "csv",
        "--sql",
        sql,
    ]);
    assert!(o.status.success(), "{}", common::text(&o));
    let t = common::text(&o);
    t.lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(String::from)
        .collect()
}

#[test]
fn resolved_baseline_pairs_four_b_tagged_jets_near_the_shifted_higgs_mass() {
    shared("models/sophonak4.onnx");
    let out = run_config("configs/resolved.toml", &["-s", "source.events=400"]);
    // Every written event has four tags and both masses; hh4b sits near (110, 105) GeV.
    let row: Vec<i64> = query_row(
        &out.path().join("resolved.parquet"),
        "SELECT COUNT(*) AS n, MIN(\"pairing.n_tagged\") AS min_tags, \
         COUNT(\"pairing.m1\") + COUNT(\"pairing.m2\") AS masses, \
         SUM(CASE WHEN in_circle(\"pairing.m1\", \"pairing.m2\", 110, 105, 25) THEN 1 ELSE 0 END) \
         AS in_region FROM events",
    )
    .iter()
    .map(|v| v.parse().unwrap())
    .collect();
    let [n, min_tags, masses, in_region] = row[..] else {
        panic!("{row:?}")
    };
    assert!(n >= 15, "{n} of 400 hh4b events with four medium tags");
    assert_eq!((min_tags, masses), (4, 2 * n));
    assert!(in_region * 2 > n, "{in_region} of {n} in the signal region");
    let query = std::fs::read_to_string(out.path().join("queries/signal_region.csv")).unwrap();
    assert_eq!(
        query,
        format!("process,events,yield\nhh4b,{in_region},{in_region}.0\n")
    );
}

#[test]
fn boosted_baseline_keeps_two_heavy_fatjets_and_scores_their_subjet_tags() {
    shared("models/sophonak4.onnx");
    let out = run_config("configs/boosted.toml", &[]);
    let row = query_row(
        &out.path().join("boosted.parquet"),
        "SELECT COUNT(*) AS n, MIN(\"boosted.n_selected\") AS min_fat, \
         MIN(LEAST(\"boosted.m_sd1\", \"boosted.m_sd2\")) > 80 AS heavy, \
         MIN(\"boosted.score\") >= 0 AND MAX(\"boosted.score\") <= 2 AS score_range FROM events",
    );
    // About 0.1% of toy hh4b events pass the boosted trigger and selection (4000 generated).
    let n: u32 = row[0].parse().unwrap();
    assert!((2..=40).contains(&n), "{row:?}");
    assert_eq!(row[1..], ["2", "true", "true"], "{row:?}");
}

#[test]
fn the_scalar_pt_sum_cut_ahead_of_ak8_loses_no_boosted_trigger_event() {
    let out = run_config("tests/configs/boosted_prefilter.toml", &[]);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("trig_report.json")).unwrap())
            .unwrap();
    let (every, prefiltered) = (path(&report, "every_event"), path(&report, "prefiltered"));
    // The prefiltered path's events are a subset of the other's (same trigger after one more
    // cut), so equal counts are equal sets.
    let passed = every["passed"].as_u64().unwrap();
    assert!(passed >= 10, "the boosted trigger passed {passed} events");
    assert_eq!(prefiltered["passed"].as_u64().unwrap(), passed);
    let cut = &prefiltered["modules"][1];
    assert_eq!(cut["label"], "ht_reachable");
    assert!(
        cut["failed"].as_u64().unwrap() > 100,
        "the cut should spare the clustering of many events: {cut}"
    );
}
