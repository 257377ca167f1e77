//! Our two-stage fit against scipy `curve_fit(method="trf")` on the committed fixture
//! (massfit/scripts/scipy_reference.py): same model, bounds, starts and logic.

use hh4b_massfit::{FitConfig, fit_scores};
use serde_json::Value;

/// Our χ² may exceed scipy's by this fraction and still count as "no worse".
const REL_TOLERANCE: f64 = 1e-3;
/// ... or by this absolute amount (χ² of a unit-sum grid is ~1e-4 to 1e-2).
const ABS_TOLERANCE: f64 = 1e-10;

#[test]
fn chi2_no_worse_than_scipy_on_95_percent() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/scipy_reference.json"
    ))
    .expect("fixture present");
    let doc: Value = serde_json::from_str(&text).expect("fixture is JSON");
    let events = doc["events"].as_array().expect("events array");
    assert_eq!(events.len(), 200);
    let cfg = FitConfig::default();
    let (mut compared, mut no_worse, mut better, mut same_point) = (0, 0, 0, 0);
    for e in events {
        let scores: Vec<f32> = e["scores"]
            .as_array()
            .expect("scores array")
            .iter()
            .map(|v| v.as_f64().expect("number") as f32)
            .collect();
        let ours = fit_scores(&scores, &cfg);
        assert!(ours.m1.is_finite() && ours.m2.is_finite() && ours.chi2.is_finite());
        let scipy = &e["scipy"];
        let Some(theirs) = scipy["chi2"].as_f64() else {
            // scipy failed where we need not: trivially no worse.
            compared += 1;
            no_worse += 1;
            continue;
        };
        compared += 1;
        if ours.chi2 <= theirs * (1.0 + REL_TOLERANCE) + ABS_TOLERANCE {
            no_worse += 1;
        }
        if ours.chi2 < theirs * (1.0 - REL_TOLERANCE) {
            better += 1;
        }
        let (m1, m2) = (
            scipy["m1"].as_f64().unwrap_or(0.0),
            scipy["m2"].as_f64().unwrap_or(0.0),
        );
        if (ours.m1 - m1).abs() < 0.5 && (ours.m2 - m2).abs() < 0.5 {
            same_point += 1;
        }
    }
    let fraction = no_worse as f64 / compared as f64;
    println!(
        "χ² no worse than scipy: {no_worse}/{compared} ({:.1}%), clearly better: {better}, \
         same estimate within 0.5 GeV: {same_point}",
        100.0 * fraction
    );
    assert!(
        fraction >= 0.95,
        "only {no_worse}/{compared} no worse than scipy"
    );
}
