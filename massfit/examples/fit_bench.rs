//! Fits per second of the two-stage fit on the 200 fixture events (or the events of another
//! file in the fixture's format, `{"events": [{"scores": [...]}, ...]}`), on one thread, and
//! how many fits ended at the iteration cap.
//!
//! `cargo run --release -p hh4b-massfit --example fit_bench [-- ROUNDS [FILE]]` (default 20
//! rounds of `tests/fixtures/scipy_reference.json`).

use hh4b_massfit::{FitConfig, FitStatus, fit_scores};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rounds: usize = std::env::args().nth(1).map_or(Ok(20), |s| s.parse())?;
    let path = std::env::args().nth(2).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/scipy_reference.json"
        )
        .into()
    });
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
    let events: Vec<Vec<f32>> = doc["events"]
        .as_array()
        .ok_or("fixture has no events")?
        .iter()
        .map(|e| {
            let scores = e["scores"].as_array().ok_or("event without scores")?;
            scores
                .iter()
                .map(|v| v.as_f64().map(|x| x as f32).ok_or("score is not a number"))
                .collect::<Result<Vec<f32>, _>>()
        })
        .collect::<Result<_, _>>()?;
    let cfg = FitConfig::default();
    let start = Instant::now();
    let (mut checksum, mut capped) = (0.0, 0);
    for _ in 0..rounds {
        for scores in &events {
            let fit = fit_scores(scores, &cfg);
            checksum += fit.m1 + fit.m2;
            capped += usize::from(fit.status == FitStatus::MaxIterations);
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let fits = rounds * events.len();
    println!(
        "rust: {fits} fits in {seconds:.2} s = {:.1} fits/s, {:.2} ms/fit, {:.1} % at the \
         iteration cap (checksum {checksum:.3})",
        fits as f64 / seconds,
        1e3 * seconds / fits as f64,
        100.0 * capped as f64 / fits as f64
    );

    Ok(())
}
