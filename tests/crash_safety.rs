//! Killing `hh4b run` at any moment never leaves an output that reads as complete: files
//! take their final names only when the job ends well. Rerunning gives the same bytes.

use std::path::Path;
use std::process::Command;

/// The outputs of configs/skim.toml (run here on 6000 events).
const OUTPUTS: [&str; 4] = [
    "skim.parquet",
    "summary.json",
    "trig_report.json",
    "time_report.json",
];

fn start(out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hh4b"))
        .args([
            "run",
            "configs/skim.toml",
            "--quiet",
            "-s",
            "source.events=6000",
            "--out",
        ])
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_killed_run_leaves_no_complete_looking_output_and_a_rerun_is_identical() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    let started = std::time::Instant::now();
    assert!(start(&reference).wait().unwrap().success());
    let full = started.elapsed();
    let bytes = |dir: &Path, name: &str| std::fs::read(dir.join(name)).ok();
    // Kill at ten moments spread over a whole run (SIGKILL: no chance to clean up).
    for k in 0..10 {
        let out = dir.path().join(format!("killed_{k}"));
        let mut child = start(&out);
        std::thread::sleep(full.mul_f64(k as f64 / 10.0));
        child.kill().unwrap();
        child.wait().unwrap();
        // Whatever exists under its final name is whole: the same bytes as the reference
        // (the reports, which hold timings, at least parse).
        for name in OUTPUTS {
            let Some(b) = bytes(&out, name) else { continue };
            if name.ends_with("_report.json") {
                serde_json::from_slice::<serde_json::Value>(&b)
                    .unwrap_or_else(|e| panic!("kill {k}: {name} is cut: {e}"));
            } else {
                assert!(
                    Some(b) == bytes(&reference, name),
                    "kill {k}: {name} is not whole"
                );
            }
        }
        // The rerun into the same directory (leftover partial files and all) is identical.
        assert!(start(&out).wait().unwrap().success());
        for name in ["skim.parquet", "summary.json"] {
            assert!(
                bytes(&out, name) == bytes(&reference, name),
                "rerun {k}: {name} differs"
            );
        }
    }
}
