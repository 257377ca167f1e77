//! Bad inputs (tests/fixtures/bad_input, made by tests/scripts/make_bad_inputs.py): with
//! `on_error = "fail"` a one-line error naming the module, the event, the entry and the
//! column, and no output under its final name; with `on_error = "skip_event"` the event is
//! skipped, counted, and the job completes. Never a panic.

mod common;

use common::{run_into, text};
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
    let o = run_into(&config, &out);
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
    // (input, event and its row in the file, what the module says)
    let cases = [
        (
            "nan.parquet",
            7,
            "entry 3 of columns part_px/part_py/part_pz/part_energy is NaN or infinite",
        ),
        (
            "inf.parquet",
            9,
            "entry 1 of columns part_px/part_py/part_pz/part_energy is NaN or infinite",
        ),
        (
            "neg_energy.parquet",
            4,
            "entry 2 of 'part_energy' is -5: particles need a positive energy",
        ),
        (
            "zero_energy.parquet",
            11,
            "entry 0 of 'part_energy' is 0: particles need a positive energy",
        ),
    ];
    for (input, event, says) in cases {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/bad_input")
            .join(input);
        let message = format!(
            "module 'ak4' (AntiKt), event {event} (row {event} of {}): {says}",
            file.display()
        );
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
fn a_file_the_parquet_reader_panics_on_is_an_error_naming_it() {
    // Found by fuzz/fuzz_targets/parquet_source.rs: a column chunk with a negative start makes
    // the parquet crate panic while decoding; we report the file and its row group instead.
    let dir = tempfile::tempdir().unwrap();
    let (ok, t, out) = run(dir.path(), "fuzz_negative_column_start.parquet", "fail");
    assert!(!ok, "{t}");
    assert!(
        t.contains("fuzz_negative_column_start.parquet, row group 0: the Parquet reader failed"),
        "{t}"
    );
    assert!(!out.join("skim.parquet").exists());
}

#[test]
fn an_output_directory_that_cannot_be_made_is_named_before_any_event() {
    let dir = tempfile::tempdir().unwrap();
    // A file where a directory should be: no one, root included, can create under it.
    let blocker = dir.path().join("not_a_dir");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out");
    let config = job(dir.path(), "empty_event.parquet", "fail");
    let o = run_into(&config, &out);
    let t = text(&o);
    assert!(!o.status.success());
    assert!(
        t.contains(&format!("cannot create output directory {}", out.display())),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
}

/// A toy job whose Parquet output (all particles of 400 events, several MB) cannot fit in
/// 1 MiB.
fn big_output_job(dir: &Path) -> PathBuf {
    let config = dir.join("big_output.toml");
    std::fs::write(
        &config,
        "[process]\nname = 'full'\n\
         [source]\ntype = 'ToySource'\nprocess = 'hh4b'\nevents = 400\nseed = 3\n\
         [modules.n]\ntype = 'Multiplicity'\ncolumn = 'part_px'\n\
         [modules.all]\ntype = 'ParquetOutput'\nfile = 'particles.parquet'\n\
         columns = ['event', 'part_*']\n\
         [paths]\np = ['n']\n[endpaths]\nout = ['all']\n",
    )
    .unwrap();
    config
}

/// What a run that cannot write its output must show: a failure naming the output file and
/// the system's reason, no panic, and nothing left under the output's final or temporary name.
fn assert_write_failure_is_clean(o: &std::process::Output, out: &Path, reason: &str) {
    let t = text(o);
    assert!(!o.status.success(), "{t}");
    assert!(
        !t.contains("panicked") && !t.contains("RUST_BACKTRACE"),
        "{t}"
    );
    let error = t.lines().find(|l| l.starts_with("error:")).unwrap_or("");
    assert!(
        error.contains("particles.parquet") && error.contains(reason),
        "the error names the file and '{reason}': {t}"
    );
    assert!(!error.contains("External"), "the system's words only: {t}");
    let left: Vec<_> = std::fs::read_dir(out)
        .map(|d| d.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(
        !left
            .iter()
            .any(|n| n.to_string_lossy().contains("particles.parquet")),
        "left behind: {left:?}"
    );
}

#[test]
fn a_file_size_limit_fails_the_job_naming_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let config = big_output_job(dir.path());
    let out = dir.path().join("out");
    // RLIMIT_FSIZE of 1 MiB, with SIGXFSZ ignored so that write() fails with EFBIG instead of
    // the signal killing the process: what a quota or a full scratch disk does, for any user.
    let o = std::process::Command::new("bash")
        .args(["-c", "trap '' XFSZ; ulimit -f 1024; exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_hh4b"))
        .args(["run", config.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_write_failure_is_clean(&o, &out, "File too large");
}

/// A 1 MiB tmpfs mounted for one test, unmounted when dropped.
struct SmallDisk(PathBuf);

impl SmallDisk {
    /// Mounts one under `dir`, or `None` where this user may not mount (not root).
    fn mount(dir: &Path) -> Option<SmallDisk> {
        let at = dir.join("small_disk");
        std::fs::create_dir(&at).unwrap();
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
            .arg(&at)
            .output()
            .is_ok_and(|o| o.status.success());
        ok.then_some(SmallDisk(at))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_fails_the_job_naming_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let Some(disk) = SmallDisk::mount(dir.path()) else {
        // Not root: the file size limit test above covers the same code path.
        eprintln!("cannot mount a tmpfs here; the full-disk case is covered by RLIMIT_FSIZE");
        return;
    };
    let config = big_output_job(dir.path());
    let out = disk.0.join("out");
    let o = run_into(&config, &out);
    assert_write_failure_is_clean(&o, &out, "No space left on device");
}
