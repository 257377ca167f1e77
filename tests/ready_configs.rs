//! Every config in `configs/`, run as the README lists it ready to run: from the root of a copy
//! of the repository, with the default output directory (no `--out`), made small with `-s`
//! only. The main job, `configs/jetfree.toml`, has its own tests (tests/workflow.rs), as has
//! the study run after it, `configs/uncertainty_ntuple.toml` (tests/uncertainty_study.rs).

mod common;

use common::{RepositoryCopy, hh4b_in, text};

/// One ready config: the command after `hh4b` (small sizes set with `-s`, or `--toys`), a
/// file the run must write (relative to the repository root) and what it must print.
struct Ready {
    config: &'static str,
    args: &'static [&'static str],
    writes: &'static str,
    prints: &'static [&'static str],
}

/// In the order run: `massfit.toml` reads what `part.toml` wrote (named on the command line,
/// so relative to where the user stands) and `massfit_apply.toml` its default input, the
/// correction `massfit.toml` wrote into out/massfit (named in the config file, so relative to
/// it: `../out/massfit/correction.json`).
const READY: [Ready; 14] = [
    Ready {
        config: "skim.toml",
        args: &["run", "configs/skim.toml", "-s", "source.events=300"],
        writes: "out/skim/skim.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "trigger.toml",
        args: &["run", "configs/trigger.toml", "-s", "source.events=150"],
        writes: "out/trigger/trig_report.json",
        prints: &["TrigReport"],
    },
    Ready {
        config: "resolved.toml",
        args: &["run", "configs/resolved.toml", "-s", "source.events=150"],
        writes: "out/resolved/resolved.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "boosted.toml",
        args: &["run", "configs/boosted.toml", "-s", "source.events=150"],
        writes: "out/boosted/boosted.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "btag_wp.toml",
        args: &["run", "configs/btag_wp.toml", "-s", "source.events=100"],
        writes: "out/btag_wp/btag_wp.txt",
        prints: &["TrigReport"],
    },
    Ready {
        config: "ntuple_trigger.toml",
        args: &["run", "configs/ntuple_trigger.toml"],
        writes: "out/ntuple_trigger/trig_report.json",
        prints: &["TrigReport"],
    },
    Ready {
        config: "ntuple_part.toml",
        args: &["run", "configs/ntuple_part.toml"],
        writes: "out/ntuple_part/part.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "delphes.toml",
        args: &["run", "configs/delphes.toml"],
        writes: "out/delphes/delphes.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "part.toml",
        args: &["run", "configs/part.toml", "-s", "source.events=150"],
        writes: "out/part/part.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "massfit.toml",
        args: &[
            "run",
            "configs/massfit.toml",
            "-s",
            "source.files=['out/part/part.parquet']",
            "-s",
            "source.rename={scores='part.scores_0'}",
        ],
        writes: "out/massfit/correction.json",
        prints: &["TrigReport"],
    },
    Ready {
        config: "massfit_apply.toml",
        args: &[
            "run",
            "configs/massfit_apply.toml",
            "-s",
            "source.files=['out/part/part.parquet']",
            "-s",
            "source.rename={scores='part.scores_0'}",
        ],
        writes: "out/massfit_apply/masses.parquet",
        prints: &["TrigReport"],
    },
    Ready {
        config: "paper_yields.toml",
        args: &["stats", "kl-scan", "--yields", "configs/paper_yields.toml"],
        writes: "",
        prints: &["kl_95cl = ["],
    },
    // The κλ scan with the uncertainty study's spreads as its scheme.
    Ready {
        config: "paper_yields.toml",
        args: &[
            "stats",
            "kl-scan",
            "--yields",
            "configs/paper_yields.toml",
            "--study",
            "configs/uncertainty_paper.toml",
            "--toys",
            "300",
        ],
        writes: "",
        prints: &[
            "# uncertainties from configs/uncertainty_paper.toml: ZZ 0.",
            "(300 toys)",
            "kl_95cl = [",
        ],
    },
    Ready {
        config: "uncertainty_paper.toml",
        args: &[
            "stats",
            "uncertainty",
            "--study",
            "configs/uncertainty_paper.toml",
            "--toys",
            "100",
            "--quiet",
        ],
        writes: "",
        prints: &["sig_unc = 0."],
    },
];

#[test]
fn every_ready_config_runs_from_the_repository_root_into_out() {
    let copy = RepositoryCopy::new();
    let root = copy.root();
    let mut listed: Vec<String> = std::fs::read_dir(root.join("configs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| {
            n.ends_with(".toml")
                && !["jetfree.toml", "uncertainty_ntuple.toml"].contains(&n.as_str())
        })
        .collect();
    listed.sort();
    let mut covered: Vec<String> = READY.iter().map(|r| r.config.to_string()).collect();
    covered.sort();
    covered.dedup();
    assert_eq!(covered, listed, "a config in configs/ without a run here");

    for ready in &READY {
        let o = hh4b_in(&root, ready.args);
        let t = text(&o);
        assert!(o.status.success(), "{}: {t}", ready.config);
        assert!(!t.contains("panicked"), "{}: {t}", ready.config);
        if !ready.writes.is_empty() {
            assert!(root.join(ready.writes).is_file(), "{}: {t}", ready.config);
        }
        for line in ready.prints {
            assert!(t.contains(line), "{}: {line:?} in {t}", ready.config);
        }
    }
    assert!(!root.join("configs/out").exists());
}
