//! `hh4b run --shard I/N` and `hh4b merge` on one machine: N shards merge into the bytes of
//! the unsharded run (toy and Parquet sources), and the merge refuses missing, failed,
//! duplicate and mismatched shards, naming them. The same through a real Slurm, for the main
//! job, is tests/slurm.rs.

mod common;

use common::{files_under, hh4b, text};
use std::path::{Path, PathBuf};

/// The skim job made small, in toy parts of 500 events.
const SKIM: [&str; 5] = [
    "configs/skim.toml",
    "-s",
    "source.events=3000",
    "-s",
    "source.part_events=500",
];

fn run(args: &[&str]) -> String {
    let o = hh4b(args);
    let t = text(&o);
    assert!(o.status.success(), "hh4b {args:?}: {t}");
    t
}

fn fails(args: &[&str]) -> String {
    let o = hh4b(args);
    let t = text(&o);
    assert!(!o.status.success(), "hh4b {args:?} succeeded: {t}");
    t
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `job` (a config and its -s) whole into `whole` and in `n` shards into `sharded`.
fn whole_and_shards(job: &[&str], whole: &Path, sharded: &Path, n: usize) {
    let mut args = vec!["run"];
    args.extend(job);
    run(&[&args[..], &["--quiet", "--out", path(whole)]].concat());
    for i in 1..=n {
        let shard = format!("{i}/{n}");
        let t = run(&[
            &args[..],
            &["--quiet", "--out", path(sharded), "--shard", &shard],
        ]
        .concat());
        assert!(t.contains(&format!("shard-{i}-of-{n}")), "{t}");
    }
}

/// Every file of `whole` is in `merged` with the same bytes, except the timing.
fn same_files(whole: &Path, merged: &Path) -> Vec<PathBuf> {
    let files: Vec<PathBuf> = files_under(whole)
        .into_iter()
        .filter(|f| f.file_name().unwrap() != "time_report.json")
        .collect();
    for relative in &files {
        let other = merged.join(relative);
        assert!(
            other.is_file(),
            "{} is not in the merge",
            relative.display()
        );
        assert!(
            std::fs::read(whole.join(relative)).unwrap() == std::fs::read(&other).unwrap(),
            "{} differs between the whole run and the merged shards",
            relative.display()
        );
    }
    files
}

#[test]
fn four_toy_shards_merge_into_the_bytes_of_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, sharded) = (tmp.path().join("whole"), tmp.path().join("sharded"));
    whole_and_shards(&SKIM, &whole, &sharded, 4);
    let manifest = std::fs::read_to_string(sharded.join("shard-2-of-4/shard.json")).unwrap();
    assert!(manifest.contains("\"shard\": \"2/4\""), "{manifest}");
    let t = run(&["merge", path(&sharded), "--quiet"]);
    assert!(t.contains("merging 4 shards"), "{t}");
    let files = same_files(&whole, &sharded);
    for expected in ["skim.parquet", "summary.json", "trig_report.json"] {
        assert!(files.iter().any(|f| f == Path::new(expected)), "{files:?}");
    }
}

/// A Parquet source is split by row groups: a file of 300-event row groups read back through
/// a histogram with float weights (sums that depend on their order) and an output.
#[test]
fn parquet_shards_by_row_group_merge_into_the_bytes_of_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let toy = tmp.path().join("toy.parquet");
    run(&[
        "generate",
        "--process",
        "qcd",
        "-n",
        "2500",
        "--seed",
        "4",
        "-o",
        path(&toy),
    ]);
    let write = tmp.path().join("write.toml");
    std::fs::write(
        &write,
        format!(
            "[process]\nname = \"write\"\n[source]\ntype = \"ParquetSource\"\nfiles = [{toy:?}]\n\
             [modules.n]\ntype = \"Multiplicity\"\ncolumn = \"part_px\"\n\
             [modules.out]\ntype = \"ParquetOutput\"\nfile = \"events.parquet\"\n\
             row_group_size = 300\nstrip_prefix = \"n.\"\n\
             columns = [\"event\", \"process\", \"pfcand_sum_HT\", \"n.n\"]\n\
             [paths]\np = [\"n\"]\n[endpaths]\ne = [\"out\"]\n"
        ),
    )
    .unwrap();
    let written = tmp.path().join("written");
    run(&["run", path(&write), "--quiet", "--out", path(&written)]);
    let read = tmp.path().join("read.toml");
    std::fs::write(
        &read,
        format!(
            "[process]\nname = \"read\"\nthreads = 2\nbatch_size = 128\n\
             [source]\ntype = \"ParquetSource\"\nfiles = [{:?}]\n\
             [modules.h]\ntype = \"Histogram1D\"\ncolumn = \"n\"\nbins = 20\n\
             range = [0.0, 400.0]\nweight = \"pfcand_sum_HT\"\nprocess = \"process\"\n\
             [modules.out]\ntype = \"ParquetOutput\"\nfile = \"copy/{{process}}.parquet\"\n\
             [endpaths]\ne = [\"h\", \"out\"]\n",
            written.join("events.parquet")
        ),
    )
    .unwrap();
    let (whole, sharded) = (tmp.path().join("whole"), tmp.path().join("sharded"));
    whole_and_shards(&[path(&read)], &whole, &sharded, 3);
    run(&["merge", path(&sharded), "--quiet"]);
    let files = same_files(&whole, &sharded);
    for expected in ["copy/qcd.parquet", "h.json", "trig_report.json"] {
        assert!(files.iter().any(|f| f == Path::new(expected)), "{files:?}");
    }
}

#[test]
fn the_merge_names_missing_failed_duplicate_and_foreign_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let sharded = tmp.path().join("sharded");
    let mut args = vec!["run"];
    args.extend(SKIM);
    args.extend(["--quiet", "--out", path(&sharded)]);
    for i in 1..=3 {
        run(&[&args[..], &["--shard", &format!("{i}/4")]].concat());
    }
    // Shard 4 of another config (another seed).
    run(&[&args[..], &["--shard", "4/4", "-s", "source.seed=2"]].concat());
    // Shard 2 failed: its directory has the error instead of a manifest.
    let two = sharded.join("shard-2-of-4");
    std::fs::remove_file(two.join("shard.json")).unwrap();
    std::fs::write(two.join("shard.failed"), "module 'ht' (Cut): disk full\n").unwrap();
    let t = fails(&["merge", path(&sharded)]);
    assert!(
        t.contains("shard-2-of-4: failed: module 'ht' (Cut): disk full"),
        "{t}"
    );
    assert!(t.contains("shard-4-of-4: shard of another config"), "{t}");
    // Shard 3 missing, shard 1 given twice.
    std::fs::remove_dir_all(sharded.join("shard-3-of-4")).unwrap();
    let copy = tmp.path().join("copy-of-1");
    copy_dir(&sharded.join("shard-1-of-4"), &copy);
    let t = fails(&[
        "merge",
        path(&sharded),
        path(&sharded.join("shard-1-of-4")),
        path(&copy),
        path(&two),
    ]);
    assert!(t.contains("shard 1/4 is there twice"), "{t}");
    assert!(t.contains("shard 3/4 is missing"), "{t}");
    assert!(t.contains("shard 4/4 is missing"), "{t}");
    // Nothing was merged.
    assert!(!sharded.join("skim.parquet").exists(), "{t}");
}

#[test]
fn shards_that_cannot_be_made_are_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(tmp.path());
    let t = fails(&[
        "run",
        "configs/skim.toml",
        "--shard",
        "1/2",
        "--max-events",
        "10",
        "--out",
        out,
    ]);
    assert!(
        tmp.path().join("shard-1-of-2/shard.failed").is_file(),
        "{t}"
    );
    assert!(
        t.contains("max_events and --shard do not go together"),
        "{t}"
    );
    let t = fails(&["run", "configs/jetfree.toml", "--shard", "1/2"]);
    assert!(t.contains("is a workflow: it is split pass by pass"), "{t}");
    assert!(t.contains("--pass infer | correct"), "{t}");
    let t = fails(&["run", "configs/skim.toml", "--shard", "3/2"]);
    assert!(t.contains("1 <= I <= N"), "{t}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            copy_dir(&p, &to.join(p.file_name().unwrap()));
        } else {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

/// Writes a job reading `files` (a TOML list) with `on_bad_file`, into a histogram and an output.
fn bad_file_job(dir: &Path, source: &str, files: &str, on_bad_file: &str) -> PathBuf {
    let config = dir.join(format!("{source}_{on_bad_file}.toml"));
    let (column, extra) = match source {
        "RootSource" => ("HT", ""),
        _ => ("pfcand_sum_HT", "\nrow_group_size = 100"),
    };
    std::fs::write(
        &config,
        format!(
            "[process]\nname = \"read\"\n\
             [source]\ntype = \"{source}\"\nfiles = {files}\non_bad_file = \"{on_bad_file}\"\n\
             [modules.h]\ntype = \"Histogram1D\"\ncolumn = \"{column}\"\nbins = 10\n\
             range = [0.0, 2000.0]\n\
             [modules.out]\ntype = \"ParquetOutput\"\nfile = \"events.parquet\"{extra}\n\
             columns = [\"{column}\"]\n\
             [endpaths]\ne = [\"h\", \"out\"]\n"
        ),
    )
    .unwrap();
    config
}

fn trig_report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("trig_report.json")).unwrap()).unwrap()
}

/// One truncated Parquet file among good ones: with `on_bad_file = "skip"` the job runs on
/// the others, names it with the reason in the TrigReport, counts only the events read, and
/// the merged shards say the same; by default the job stops naming it.
#[test]
fn a_truncated_parquet_file_is_skipped_named_and_not_counted() {
    let tmp = tempfile::tempdir().unwrap();
    for seed in 1..=3 {
        let file = tmp.path().join(format!("in_{seed}.parquet"));
        run(&[
            "generate",
            "--process",
            "qcd",
            "-n",
            "300",
            "--seed",
            &seed.to_string(),
            "-o",
            path(&file),
        ]);
    }
    let bad = tmp.path().join("in_2.parquet");
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let files = format!("[{:?}]", tmp.path().join("in_*.parquet"));

    let t = fails(&[
        "run",
        path(&bad_file_job(tmp.path(), "ParquetSource", &files, "fail")),
        "--out",
        path(&tmp.path().join("f")),
    ]);
    assert!(
        t.contains("in_2.parquet is not a readable Parquet file"),
        "{t}"
    );

    let skip = bad_file_job(tmp.path(), "ParquetSource", &files, "skip");
    let whole = tmp.path().join("whole");
    let t = run(&["run", path(&skip), "--out", path(&whole)]);
    assert!(t.contains("1 input file(s) skipped"), "{t}");
    assert!(t.contains("TrigReport: 600 events read"), "{t}");
    let report = trig_report(&whole);
    assert_eq!(report["events_read"], 600, "{report}");
    let skipped = report["skipped_files"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{report}");
    assert!(
        skipped[0]["file"]
            .as_str()
            .unwrap()
            .ends_with("in_2.parquet"),
        "{report}"
    );
    assert!(
        skipped[0]["reason"]
            .as_str()
            .unwrap()
            .contains("not a readable Parquet file"),
        "{report}"
    );
    let hist: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("h.json")).unwrap()).unwrap();
    assert!(hist.to_string().contains("\"entries\":600"), "{hist}");

    // Two shards and the merge: the same files, the skipped one named once.
    let sharded = tmp.path().join("sharded");
    for i in 1..=2 {
        run(&[
            "run",
            path(&skip),
            "--quiet",
            "--out",
            path(&sharded),
            "--shard",
            &format!("{i}/2"),
        ]);
    }
    run(&["merge", path(&sharded), "--quiet"]);
    same_files(&whole, &sharded);
    assert_eq!(
        trig_report(&sharded)["skipped_files"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
}

/// The same for ROOT: a truncated copy of a good file is skipped, named, not counted.
#[test]
fn a_truncated_root_file_is_skipped_named_and_not_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("rootio/tests/data/ntuple_uproot.root");
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(tmp.path().join("b.root"), &bytes[..bytes.len() / 3]).unwrap();
    let files = format!("[{good:?}, {:?}, {good:?}]", tmp.path().join("b.root"));
    let t = fails(&[
        "run",
        path(&bad_file_job(tmp.path(), "RootSource", &files, "fail")),
        "--out",
        path(&tmp.path().join("f")),
    ]);
    assert!(t.contains("b.root"), "{t}");
    let out = tmp.path().join("skip");
    let t = run(&[
        "run",
        path(&bad_file_job(tmp.path(), "RootSource", &files, "skip")),
        "--out",
        path(&out),
    ]);
    assert!(t.contains("TrigReport: 600 events read"), "{t}");
    let report = trig_report(&out);
    let skipped = report["skipped_files"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{report}");
    assert!(
        skipped[0]["file"].as_str().unwrap().ends_with("b.root"),
        "{report}"
    );
}

/// `hh4b submit --dry-run` writes and prints the batch scripts of a job without Slurm: an
/// array of the shards on their cores, and the merge after it.
#[test]
fn submit_dry_run_prints_the_array_and_the_merge_after_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("skim");
    let t = run(&[
        "submit",
        "configs/skim.toml",
        "--slurm",
        "--shards",
        "3",
        "--cpus-per-task",
        "2",
        "--time",
        "1:00:00",
        "--mem",
        "2G",
        "--out",
        path(&out),
        "-s",
        "source.events=300",
        "--dry-run",
    ]);
    for needle in [
        "#SBATCH --array=1-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=1:00:00",
        "#SBATCH --mem=2G",
        "--shard \"$SLURM_ARRAY_TASK_ID/3\" --threads 2",
        "-s 'source.events=300'",
        "--dependency=afterok:<skim-shards> --kill-on-invalid-dep=yes",
        "merge '",
        "dry run: nothing submitted",
    ] {
        assert!(t.contains(needle), "'{needle}' missing: {t}");
    }
    assert!(out.join("slurm/skim-shards.sbatch").is_file(), "{t}");
    assert!(!out.join("slurm/submit.json").exists(), "{t}");
    let t = fails(&["submit", "configs/skim.toml", "--shards", "3"]);
    assert!(t.contains("--slurm"), "{t}");
    let t = fails(&["submit", "--status", path(tmp.path())]);
    assert!(t.contains("has no submission"), "{t}");
}
