//! The same events give the same results whatever the thread count and batch size: the ParT
//! chain (jets, SophonAK4, the trigger, event features, a three-model ensemble) and the
//! resolved baseline, compared value by value.
//!
//! The thread count changes nothing, to the bit: batches are cut by the source and each is
//! processed whole. The batch size decides which jets and events share an inference call,
//! and tract's kernels round differently for different batch shapes, so scores may differ
//! in their last bits (relative 1e-6 seen); everything else, the selected events included,
//! is identical.

mod common;

use common::{hh4b, shared, text};
use std::path::Path;

/// Runs `config` on `events` toy events with `threads` and `batch`, and returns its ntuple
/// `file` as CSV ordered by event.
fn ntuple_csv(
    config: &str,
    file: &str,
    events: u32,
    threads: u32,
    batch: u32,
    out: &Path,
) -> String {
    let o = hh4b(&[
        "run",
        config,
        "--quiet",
        "--threads",
        &threads.to_string(),
        "-s",
        &format!("source.events={events}"),
        "-s",
        &format!("process.batch_size={batch}"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = hh4b(&[
        "yields",
        out.join(file).to_str().unwrap(),
        "--format",
        "csv",
        "--sql",
        "SELECT * FROM events ORDER BY event",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// Splits CSV text into rows of fields.
fn rows(csv: &str) -> Vec<Vec<&str>> {
    csv.lines().map(|l| l.split(',').collect()).collect()
}

/// Equal fields, or both numbers within a relative 1e-5 (list cells split on their commas).
fn close(a: &str, b: &str) -> bool {
    let number = |s: &str| {
        s.trim_matches(|c| matches!(c, '"' | '[' | ']' | ' '))
            .parse::<f64>()
    };
    a == b
        || match (number(a), number(b)) {
            (Ok(x), Ok(y)) => (x - y).abs() <= 1e-5 * x.abs().max(y.abs()).max(1e-3),
            _ => false,
        }
}

fn same_for_every_thread_count_and_batch_size(config: &str, file: &str, events: u32) {
    shared("models/sophonak4.onnx");
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: u32, batch: u32| {
        let out = dir.path().join(format!("t{threads}_b{batch}"));
        ntuple_csv(config, file, events, threads, batch, &out)
    };
    let reference = run(1, 64);
    assert!(reference.lines().count() > 5, "{reference}");
    for threads in [2, 8] {
        assert!(
            run(threads, 64) == reference,
            "{config}: {threads} threads differ from 1"
        );
    }
    for batch in [7, 4096] {
        let got = run(2, batch);
        let (a, b) = (rows(&reference), rows(&got));
        assert_eq!(
            a.len(),
            b.len(),
            "{config}: batch {batch} selects other events"
        );
        for (ra, rb) in a.iter().zip(&b) {
            assert!(
                ra.len() == rb.len() && ra.iter().zip(rb).all(|(x, y)| close(x, y)),
                "{config}: batch {batch}:\n{ra:?}\n{rb:?}"
            );
        }
    }
}

#[test]
fn part_chain_is_the_same_for_any_threads_and_batch_size() {
    same_for_every_thread_count_and_batch_size("configs/part.toml", "part.parquet", 150);
}

#[test]
fn resolved_baseline_is_the_same_for_any_threads_and_batch_size() {
    same_for_every_thread_count_and_batch_size("configs/resolved.toml", "resolved.parquet", 300);
}
