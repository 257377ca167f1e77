//! What the end-to-end tests of the `hh4b` binary share: running it, reading what it printed,
//! and finding the published models and configs in ../shared.

#![allow(dead_code)] // each test file uses its own part of these helpers

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `hh4b` with `args` in the workspace root.
pub fn hh4b(args: &[&str]) -> Output {
    hh4b_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// Runs `hh4b` with `args` in `dir`, as a user standing there would.
pub fn hh4b_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hh4b"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("hh4b runs")
}

/// A copy of the repository as a user's fresh clone has it, for runs that write where they
/// are run: `<tmp>/hh4b` holds what the ready configs read (configs/, models/, the ROOT
/// fixtures), and `<tmp>/shared` is ../shared, as beside the real clone.
pub struct RepositoryCopy {
    dir: tempfile::TempDir,
}

impl RepositoryCopy {
    /// Copies the parts of the repository the configs read.
    pub fn new() -> RepositoryCopy {
        let dir = tempfile::tempdir().unwrap();
        let from = Path::new(env!("CARGO_MANIFEST_DIR"));
        for part in ["configs", "models", "rootio/tests/data"] {
            copy_dir(&from.join(part), &dir.path().join("hh4b").join(part));
        }
        let shared = from.join("../shared");
        assert!(
            shared.is_dir(),
            "../shared is needed by this test (CI has it)"
        );
        std::os::unix::fs::symlink(
            std::fs::canonicalize(shared).unwrap(),
            dir.path().join("shared"),
        )
        .unwrap();
        RepositoryCopy { dir }
    }

    /// The copy's root, where the README's commands are run.
    pub fn root(&self) -> PathBuf {
        self.dir.path().join("hh4b")
    }

    /// A folder outside the copy, made on first use.
    pub fn elsewhere(&self) -> PathBuf {
        let p = self.dir.path().join("elsewhere");
        std::fs::create_dir_all(&p).unwrap();
        p
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        match entry.file_type().unwrap().is_dir() {
            true => copy_dir(&entry.path(), &target),
            false => {
                std::fs::copy(entry.path(), target).unwrap();
            }
        }
    }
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

/// Pass 1's samples for the tests: enough of each process that every strategy has signal and
/// background.
const SMALL: &str = "infer:source.samples=[{process='hh4b', events=1500}, \
                     {process='zz4b', events=300}, {process='zh4b', events=300}, \
                     {process='qcd', events=6000}, {process='ttbar', events=600}]";

/// Pass 2's jet-free region for the tests (working-point scan and ROC), four times the paper's
/// ellipse on each axis: the toy ParT models barely resolve the masses yet (issue 9), so on
/// these small samples the paper's (15, 10) GeV ellipse holds one or two events, and whether
/// one is signal and one background turned on the last bits of the scores. The plumbing under
/// test is the same.
const WIDE_REGION: [&str; 2] = [
    "correct:analysis.wp_scan.region='in_ellipse(m1, m2, 125, 125, 60, 40)'",
    "correct:analysis.roc.strategies.jetfree='SELECT d AS score, weight, is_signal FROM events \
     WHERE jetfree AND in_ellipse(m1, m2, 125, 125, 60, 40)'",
];

/// `configs/jetfree.toml` made small for the tests: `-s` arguments with [`SMALL`] and
/// [`WIDE_REGION`]. The samples file's n_gen then no longer matches, which changes weights,
/// not the plumbing.
pub const JETFREE_SMALL: [&str; 6] = ["-s", SMALL, "-s", WIDE_REGION[0], "-s", WIDE_REGION[1]];

/// Every file under `root`, relative to it, sorted.
pub fn files_under(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    files.sort();
    files
}

/// Writes one Parquet file of the named columns.
pub fn write_columns(path: &Path, columns: Vec<(&str, hh4b_framework::arrow::array::ArrayRef)>) {
    let batch = hh4b_framework::arrow::array::RecordBatch::try_from_iter(columns).unwrap();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let file = std::fs::File::create(path).unwrap();
    let mut writer = parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
}
