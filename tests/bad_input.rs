//! Bad inputs (tests/fixtures/bad_input, made by tests/scripts/make_bad_inputs.py): with
//! `on_error = "fail"` a one-line error naming the module, the event, the entry and the
//! column, and no output under its final name; with `on_error = "skip_event"` the event is
//! skipped, counted, and the job completes. Never a panic.

mod common;

use common::{hh4b, text};
use std::path::{Path, PathBuf};

/// A job reading `input` through AntiKt and the 4j trigger into a Parquet skim.
fn job(dir: &Path, input: &str, on_error: &str) -> PathBuf {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bad_input")
        .join(input);
    let config = dir.join(format!("{input}.{on_error}.toml"));
    std::fs::write(
        &config,
        format!(
            "[process]\nname = 'bad'\non_error = '{on_error}'\n\
             [source]\ntype = 'ParquetSource'\nfiles = ['{}']\n\
             [modules.ak4]\ntype = 'AntiKt'\nradius = 0.4\npt_min = 15.0\n\
             [modules.four_jet]\ntype = 'FourJet'\njets = 'ak4'\n\
             [modules.skim]\ntype = 'ParquetOutput'\nfile = 'skim.parquet'\ncolumns = ['event']\n\
             [paths]\np = ['ak4']\n[endpaths]\nout = ['skim']\n",
            fixture.display()
        ),
    )
    .unwrap();
    config
}

/// Runs `input` with `on_error`; returns (success, everything printed, output directory).
fn run(dir: &Path, input: &str, on_error: &str) -> (bool, String, PathBuf) {
    let out = dir.join(format!("out_{input}_{on_error}"));
    let config = job(dir, input, on_error);
    let o = hh4b(&[
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(
        !t.contains("panicked") && !t.contains("RUST_BACKTRACE"),
        "{t}"
    );
    (o.status.success(), t, out)
}

#[test]
fn defective_particles_name_module_event_entry_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "nan.parquet",
            "module 'ak4' (AntiKt), event 7: entry 3 of columns part_px/part_py/part_pz/part_energy is NaN or infinite",
        ),
        (
            "inf.parquet",
            "module 'ak4' (AntiKt), event 9: entry 1 of columns part_px/part_py/part_pz/part_energy is NaN or infinite",
        ),
        (
            "neg_energy.parquet",
            "module 'ak4' (AntiKt), event 4: entry 2 of 'part_energy' is -5: particles need a positive energy",
        ),
        (
            "zero_energy.parquet",
            "module 'ak4' (AntiKt), event 11: entry 0 of 'part_energy' is 0: particles need a positive energy",
        ),
    ];
    for (input, message) in cases {
        let (ok, t, out) = run(dir.path(), input, "fail");
        assert!(!ok, "{input}: {t}");
        assert_eq!(
            t.lines().filter(|l| l.starts_with("error:")).count(),
            1,
            "{t}"
        );
        assert!(t.contains(&format!("error: {message}\n")), "{input}: {t}");
        assert!(
            !out.join("skim.parquet").exists(),
            "{input}: an output reads as complete"
        );
        // Skipping: the one bad event is dropped and counted, the other 19 are written.
        let (ok, t, out) = run(dir.path(), input, "skip_event");
        assert!(ok, "{input}: {t}");
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("trig_report.json")).unwrap()).unwrap();
        assert_eq!(
            (
                report["events_read"].as_u64(),
                report["events_skipped"].as_u64()
            ),
            (Some(20), Some(1)),
            "{input}"
        );
        assert!(out.join("skim.parquet").exists());
    }
}

#[test]
fn an_event_without_particles_is_valid_and_a_wrong_type_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, t, out) = run(dir.path(), "empty_event.parquet", "fail");
    assert!(ok, "{t}");
    assert!(out.join("skim.parquet").exists());
    let (ok, t, _) = run(dir.path(), "wrong_type.parquet", "fail");
    assert!(!ok);
    assert!(t.contains("part_px") && t.contains("Int32"), "{t}");
}

#[test]
fn an_output_directory_that_cannot_be_made_is_named_before_any_event() {
    let dir = tempfile::tempdir().unwrap();
    // A file where a directory should be: no one, root included, can create under it.
    let blocker = dir.path().join("not_a_dir");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out");
    let config = job(dir.path(), "empty_event.parquet", "fail");
    let o = hh4b(&[
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(!o.status.success());
    assert!(
        t.contains(&format!("cannot create output directory {}", out.display())),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
}
