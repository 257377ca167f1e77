//! What the end-to-end tests of the `hh4b` binary share: running it, reading what it printed,
//! and finding the published models and configs in ../shared.

#![allow(dead_code)] // each test file uses its own part of these helpers

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `hh4b` with `args` in the workspace root.
pub fn hh4b(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hh4b"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("hh4b runs")
}

/// Runs `hh4b run CONFIG --quiet --out OUT` (success or not).
pub fn run_into(config: &Path, out: &Path) -> Output {
    hh4b(&[
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// Everything it printed, stdout then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A file of ../shared beside the workspace; fails the test with a clear message if absent
/// (CI has ../shared).
pub fn shared(relative: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared")
        .join(relative);
    assert!(
        p.exists(),
        "{} is needed by this test (it is in ../shared in CI)",
        p.display()
    );
    p
}

/// Runs a ready config with `args` into a fresh directory, which it returns; the run must
/// succeed.
pub fn run_config(config: &str, args: &[&str]) -> tempfile::TempDir {
    let out = tempfile::tempdir().unwrap();
    let mut all = vec![
        "run",
        config,
        "--quiet",
        "--out",
        out.path().to_str().unwrap(),
    ];
    all.extend(args);
    let o = hh4b(&all);
    assert!(o.status.success(), "{}", text(&o));
    out
}
