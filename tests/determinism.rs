//! The same events give the same results whatever the thread count and batch size: the ParT
//! chain (jets, SophonAK4, the trigger, event features, a three-model ensemble) and the
//! resolved baseline, compared byte for byte.
//!
//! The thread count changes nothing because batches are cut by the source and each is
//! processed whole. The batch size decides which jets and events share an inference call and
//! how far each is zero-padded; that padding is exact (docs/RELIABILITY.md), so an item's
//! scores do not depend on its company (onnx/tests/batch_invariance.rs) and the batch size
//! changes nothing either.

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

fn same_for_every_thread_count_and_batch_size(config: &str, file: &str, events: u32) {
    shared("models/sophonak4.onnx");
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: u32, batch: u32| {
        let out = dir.path().join(format!("t{threads}_b{batch}"));
        ntuple_csv(config, file, events, threads, batch, &out)
    };
    let reference = run(1, 64);
    assert!(reference.lines().count() > 5, "{reference}");
    for (threads, batch) in [(2, 64), (8, 64), (2, 7), (2, 4096)] {
        assert!(
            run(threads, batch) == reference,
            "{config}: {threads} threads and batch size {batch} differ from 1 thread and 64"
        );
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
