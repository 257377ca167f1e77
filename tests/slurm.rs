//! The main job through a real Slurm: `hh4b submit configs/jetfree.toml --slurm --shards 4`
//! (both passes, each a job array and a merge after it), one shard made to fail, the merge
//! refusing it by name, `--resubmit` completing the job, and the merged outputs equal to a
//! run on one machine.
//!
//! Needs a Slurm that takes jobs on this machine: `tools/slurm_local.sh start` brings up a
//! single-node one (as root; `.ci/run` does it). Without one the test fails and says so.

mod common;

use common::{JETFREE_SMALL, files_under, hh4b, text};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Toy parts small enough for every shard to have some; row groups small enough that pass 2
/// is split too.
const SPLITTABLE: [&str; 4] = [
    "-s",
    "infer:source.part_events=1000",
    "-s",
    "infer:modules.ntuple.row_group_size=256",
];

fn slurm_is_up() -> bool {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/slurm_local.sh");
    let ok = |arg: &str| {
        Command::new(&script)
            .arg(arg)
            .status()
            .is_ok_and(|s| s.success())
    };
    ok("status") || ok("start")
}

fn hh4b_ok(args: &[&str]) -> String {
    let o = hh4b(args);
    let t = text(&o);
    assert!(o.status.success(), "hh4b {args:?}: {t}");
    t
}

/// Waits until no job of the submission in `out` is in Slurm's queue; its status then.
fn wait_for(out: &str) -> String {
    let start = Instant::now();
    loop {
        let t = hh4b_ok(&["submit", "--status", out]);
        if t.contains("no job of this submission is in Slurm's queue") {
            return t;
        }
        assert!(
            start.elapsed() < Duration::from_secs(1200),
            "still in Slurm's queue after 20 minutes: {t}"
        );
        std::thread::sleep(Duration::from_secs(2));
    }
}

/// The row of `pass` in a status table: shards, done, running, waiting, failed, not run, merged.
fn row<'a>(status: &'a str, pass: &str) -> Vec<&'a str> {
    let line = status
        .lines()
        .find(|l| l.split_whitespace().next() == Some(pass))
        .unwrap_or_else(|| panic!("no row for {pass}: {status}"));
    line.split_whitespace().skip(1).collect()
}

#[test]
fn the_main_job_in_four_slurm_shards_fails_by_name_resubmits_and_equals_one_run() {
    assert!(
        slurm_is_up(),
        "this test needs Slurm on this machine: `tools/slurm_local.sh start` (as root) failed"
    );
    let tmp = tempfile::tempdir().unwrap();
    let (whole, slurm) = (tmp.path().join("whole"), tmp.path().join("slurm"));
    let (whole_s, slurm_s) = (whole.to_str().unwrap(), slurm.to_str().unwrap());
    let job: Vec<&str> = JETFREE_SMALL.iter().chain(&SPLITTABLE).copied().collect();
    // One machine, one core (as each shard has).
    let mut args = vec![
        "run",
        "configs/jetfree.toml",
        "--quiet",
        "--threads",
        "1",
        "--out",
        whole_s,
    ];
    args.extend(&job);
    hh4b_ok(&args);

    // Shard 3 of pass 1 cannot make its directory: it fails, and pass 2 never runs.
    std::fs::create_dir_all(slurm.join("infer")).unwrap();
    std::fs::write(slurm.join("infer/shard-3-of-4"), "in the way").unwrap();
    let mut args = vec![
        "submit",
        "configs/jetfree.toml",
        "--slurm",
        "--shards",
        "4",
        "--out",
        slurm_s,
    ];
    args.extend(&job);
    let t = hh4b_ok(&args);
    assert!(t.contains("infer: shards 1-4 as job"), "{t}");
    let status = wait_for(slurm_s);
    assert_eq!(
        row(&status, "infer"),
        ["4", "3", "0", "0", "1", "0", "no"],
        "{status}"
    );
    assert_eq!(
        row(&status, "correct"),
        ["4", "0", "0", "0", "0", "4", "no"],
        "{status}"
    );
    assert!(status.contains("infer shard 3/4: failed"), "{status}");
    assert!(
        slurm.join("slurm/logs/infer-shard-3-of-4.log").is_file(),
        "{status}"
    );
    let o = hh4b(&["merge", slurm.join("infer").to_str().unwrap()]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("shard-3-of-4"), "{t}");
    assert!(!slurm.join("infer/ntuple.parquet").exists(), "{t}");

    std::fs::remove_file(slurm.join("infer/shard-3-of-4")).unwrap();
    let t = hh4b_ok(&["submit", "--resubmit", slurm_s]);
    assert!(t.contains("infer: resubmitting shard(s) 3 of 4"), "{t}");
    assert!(t.contains("infer: shards 3 as job"), "{t}");
    let status = wait_for(slurm_s);
    for pass in ["infer", "correct"] {
        assert_eq!(
            row(&status, pass),
            ["4", "4", "0", "0", "0", "0", "yes"],
            "{status}"
        );
    }

    let mut compared = 0;
    for relative in files_under(&whole) {
        let name = relative.file_name().unwrap().to_string_lossy();
        let ours = std::fs::read(whole.join(&relative)).unwrap();
        let theirs = std::fs::read(slurm.join(&relative))
            .unwrap_or_else(|_| panic!("{} not merged", relative.display()));
        match name.as_ref() {
            "time_report.json" => continue,
            // The report's timing lines differ; everything else is the same.
            "report.md" => {
                let untimed = |b: &[u8]| -> Vec<String> {
                    String::from_utf8_lossy(b)
                        .lines()
                        .filter(|l| !l.contains(" events/s."))
                        .map(str::to_string)
                        .collect()
                };
                assert_eq!(untimed(&ours), untimed(&theirs), "report.md");
            }
            _ => assert!(ours == theirs, "{} differs", relative.display()),
        }
        compared += 1;
    }
    assert!(compared >= 40, "only {compared} files compared");
}
