//! The main job, `configs/jetfree.toml`: two passes from one command, the report, and what a
//! failing pass leaves behind. Small samples (the full sizes are for `cargo run --release`);
//! the samples file's n_gen then no longer matches, which changes weights, not the plumbing.

mod common;

use common::{JETFREE_SMALL, RepositoryCopy, hh4b, hh4b_in, text};
use std::path::Path;

fn run_workflow(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        "configs/jetfree.toml",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(JETFREE_SMALL);
    args.extend(extra);
    hh4b(&args)
}

/// The README's first command as written (`hh4b run configs/jetfree.toml`, no `--out`), from
/// the root of a copy of the repository, made small with `-s` only.
#[test]
fn the_readme_command_as_written_runs_both_passes_and_writes_out_jetfree_report_md() {
    let copy = RepositoryCopy::new();
    let mut args = vec!["run", "configs/jetfree.toml"];
    args.extend(JETFREE_SMALL);
    let o = hh4b_in(&copy.root(), &args);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.lines().last(),
        Some("report: out/jetfree/report.md"),
        "{t}"
    );
    check_main_job_outputs(&copy.root().join("out/jetfree"), &t);
    // Nothing was written beside the configs (the relative {out} of issue 21 landed there).
    for stray in ["configs/out", "configs/jetfree/out"] {
        assert!(!copy.root().join(stray).exists(), "{stray} written: {t}");
    }
}

/// The same from another directory with the config's absolute path: the inputs are found
/// relative to the config files, the outputs land in `out/jetfree` where the user stands.
#[test]
fn the_main_job_run_from_another_directory_reads_its_files_and_writes_where_it_is_run() {
    let copy = RepositoryCopy::new();
    let config = copy.root().join("configs/jetfree.toml");
    let mut args = vec!["run", config.to_str().unwrap(), "--quiet"];
    args.extend(JETFREE_SMALL);
    let o = hh4b_in(&copy.elsewhere(), &args);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("report: out/jetfree/report.md"), "{t}");
    check_main_job_outputs(&copy.elsewhere().join("out/jetfree"), &t);
    assert!(!copy.root().join("out").exists(), "{t}");
}

/// The files, report sections and plots of a run of the main job into `out` (`t`: what it
/// printed).
fn check_main_job_outputs(out: &Path, t: &str) {
    for file in [
        "infer/ntuple.parquet",
        "infer/correction.json",
        "infer/trig_report.json",
        "correct/ntuple/hh4b.parquet",
        "correct/ntuple/qcd.parquet",
        "correct/queries/masses.md",
        "correct/queries/wp_scan.csv",
        "correct/queries/roc.md",
        "correct/wp_scan.png",
        "correct/roc.png",
        "correct/roc_boost.png",
        "correct/boost_shapes.png",
        "correct/d_vs_d_qcd.png",
        "correct/trig_report.json",
    ] {
        assert!(out.join(file).is_file(), "{file} missing: {t}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "# Jet-free HH→4b on toy events",
        "## Pass 1: `infer`",
        "## Pass 2: `correct`",
        "TrigReport: 8700 events read",
        "### masses\n\n| process |",
        "### peaks\n\n| process | events | peak_m1 | peak_m2 |",
        "### diagonal",
        "### d_vs_resolved\n\n| hh4b_efficiency |",
        "### wp_scan\n\noptimum: d > ",
        "### roc\n\nbackground kept at equal signal yields",
        "background_jetfree",
        "background_resolved",
        "background_boosted",
        "background_maxbin",
        "### d_vs_d_qcd\n\n| hh4b_efficiency | process |",
        "### boost_shapes\n\n| process | pt_low |",
        "### roc_boost\n\nbackground kept at equal signal yields",
        "background_d_140_200",
        "](correct/roc_boost.png)",
        "](correct/boost_shapes.png)",
        "](correct/roc.png)",
        "](correct/wp_scan.png)",
    ] {
        assert!(
            report.contains(needle),
            "'{needle}' missing from the report:\n{report}"
        );
    }
    // D against the resolved score at equal hh4b efficiency: each threshold keeps its target
    // share of the hh4b events (to one event), and never more QCD events than there are.
    let csv = std::fs::read_to_string(out.join("correct/queries/d_vs_resolved.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |row: &[&str], name: &str| -> Option<f64> {
        let k = header.iter().position(|h| *h == name).unwrap();
        row[k].parse().ok()
    };
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8, "{csv}");
    for row in &rows {
        let target = column(row, "hh4b_efficiency").unwrap();
        let kept = column(row, "hh4b_kept_by_d").unwrap();
        assert!((kept - target).abs() < 0.01, "{csv}");
        let qcd = column(row, "qcd_events").unwrap();
        assert!(
            qcd > 0.0 && column(row, "qcd_kept_by_d").unwrap() <= qcd,
            "{csv}"
        );
        if let Some(kept) = column(row, "hh4b_kept_by_resolved") {
            assert!((kept - target).abs() < 0.01, "{csv}");
            // the error is the root of the events kept by exactly one of the two: at least
            // their difference and at most their sum
            let (by_d, by_r) = (
                column(row, "qcd_kept_by_d").unwrap(),
                column(row, "qcd_kept_by_resolved").unwrap(),
            );
            let error = column(row, "difference_error").unwrap();
            assert!(
                error >= (by_r - by_d).abs().sqrt() - 0.05 && error <= (by_r + by_d).sqrt() + 0.05,
                "{csv}"
            );
        }
    }
    // Every plot the report links exists.
    for link in report.split("](").skip(1) {
        let target = &link[..link.find(')').unwrap()];
        assert!(out.join(target).is_file(), "{target}");
    }
}

#[test]
fn a_failing_second_pass_is_named_and_leaves_no_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("jetfree");
    let o = run_workflow(
        &out,
        &[
            "-s",
            "correct:modules.corrected.file=no/such/correction.json",
        ],
    );
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("pass 'correct'") && t.contains("no/such/correction.json"),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
    assert!(
        out.join("infer/ntuple.parquet").is_file(),
        "pass 1 finished: {t}"
    );
    assert!(!out.join("report.md").exists());
}

#[test]
fn the_workflow_validates_and_names_a_mistake_in_any_pass() {
    let o = hh4b(&["validate", "configs/jetfree.toml"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("jetfree/infer.toml: OK"), "{t}");
    assert!(t.contains("configs/jetfree.toml: OK (2 passes)"), "{t}");
    let o = hh4b(&[
        "validate",
        "configs/jetfree.toml",
        "-s",
        "correct:modules.plane.binz=3",
    ]);
    assert!(!o.status.success());
    let o = hh4b(&[
        "validate",
        "configs/jetfree.toml",
        "-s",
        "corect:process.threads=1",
    ]);
    let t = text(&o);
    assert!(!o.status.success());
    assert!(
        t.contains("no pass called 'corect' (did you mean 'correct'?)"),
        "{t}"
    );
}
