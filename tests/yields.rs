//! `hh4b yields`, `wp-scan`, `roc`, `stats kl-scan --plot`, `btag-wp` and a job's `[analysis]`
//! queries, end to end on the committed test ntuple (yields/tests/fixtures).

mod common;

use common::{hh4b, run_into, shared, text};
use std::path::Path;

const SAMPLES: &str = "yields/tests/fixtures/samples.toml";

#[test]
fn yields_prints_every_format() {
    let sql = "SELECT process, SUM(weight) AS yield FROM events \
               WHERE in_ellipse(m1, m2, 125, 125, 15, 10) GROUP BY process ORDER BY process";
    let csv = hh4b(&[
        "yields",
        "--samples",
        SAMPLES,
        "--format",
        "csv",
        "--sql",
        sql,
    ]);
    assert!(csv.status.success(), "{}", text(&csv));
    assert_eq!(
        String::from_utf8_lossy(&csv.stdout),
        "process,yield\nhh4b,20.0\nqcd,300.0\nttbar,500.0\n"
    );
    let md = hh4b(&[
        "yields",
        "--samples",
        SAMPLES,
        "--format",
        "markdown",
        "--sql",
        sql,
    ]);
    assert!(String::from_utf8_lossy(&md.stdout).starts_with("| process | yield |\n|---|---:|"));
    // Plain files as one table, no samples file: 5 + 6 + 2 events.
    let files = hh4b(&[
        "yields",
        "yields/tests/fixtures",
        "--format",
        "json",
        "--sql",
        "SELECT COUNT(*) AS n FROM events",
    ]);
    assert!(files.status.success(), "{}", text(&files));
    let json: serde_json::Value = serde_json::from_slice(&files.stdout).unwrap();
    // ttbar's extra column makes the schemas differ; DataFusion merges them.
    assert_eq!(json[0]["n"], 13);
}

#[test]
fn yields_errors_are_one_line_and_name_the_problem() {
    let typo = hh4b(&[
        "yields",
        "--samples",
        SAMPLES,
        "--sql",
        "SELECT m3 FROM events",
    ]);
    assert!(!typo.status.success());
    let e = text(&typo);
    assert!(e.contains("query '--sql'") && e.contains("m3"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    let missing = hh4b(&["yields", "no/such/dir/*.parquet", "--sql", "SELECT 1"]);
    assert!(text(&missing).contains("no Parquet file matches 'no/such/dir/*.parquet'"));
}

#[test]
fn wp_scan_with_the_qcd_trick_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("wp.png");
    let o = hh4b(&[
        "wp-scan",
        "--samples",
        SAMPLES,
        "--score",
        "d_ens",
        "--where",
        "path_p4j3b",
        "--thresholds",
        "0,0.9999",
        "--loose-process",
        "qcd",
        "--loose-window",
        "in_circle(m1, m2, 125, 125, 45)",
        "--format",
        "csv",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    // See yields/tests/sql.rs for the hand count: TF = 0.75, QCD 300 then 75.
    assert!(
        out.contains("threshold,hh4b,qcd,ttbar,s,b,Z_A\n0.0,20.0,300.0,500.0,20.0,800.0,"),
        "{out}"
    );
    assert!(out.contains("transfer factor = 0.75000"), "{out}");
    assert!(
        out.contains("best: d_ens > 0.9999 with s = 10.0000, b = 75.0000"),
        "{out}"
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

/// Runs `args` with `--plot FILE.png`; it must succeed, print `expect` and write a PNG.
fn assert_plots(args: &[&str], expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("plot.png");
    let mut args = args.to_vec();
    args.extend(["--plot", png.to_str().unwrap()]);
    let o = hh4b(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(expect), "{}", text(&o));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

#[test]
fn roc_of_two_strategies() {
    assert_plots(
        &[
            "roc",
            "--samples",
            SAMPLES,
            "--strategy",
            "ellipse=SELECT d_ens AS score, weight, is_signal FROM events WHERE in_ellipse(m1, m2, 125, 125, 15, 10)",
            "--strategy",
            "all=SELECT d_ens AS score, weight, is_signal FROM events",
        ],
        "all: ",
    );
}

#[test]
fn kl_scan_plots_the_four_schemes() {
    assert_plots(
        &["stats", "kl-scan", "--yields", "configs/paper_yields.toml"],
        "kl_95cl = [",
    );
}

/// Runs the job `config` into `out/` beside it, which it returns; the run must succeed.
fn run_job(config: &Path) -> std::path::PathBuf {
    let out = config.parent().unwrap().join("out");
    let o = run_into(config, &out);
    assert!(o.status.success(), "{}", text(&o));
    out
}

#[test]
fn analysis_queries_run_at_the_end_of_a_job() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("job.toml");
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join(SAMPLES);
    std::fs::write(
        &config,
        format!(
            r#"
[process]
name = "with_queries"
[source]
type = "ToySource"
process = "qcd"
events = 50
[modules.n]
type = "Multiplicity"
column = "part_px"
[modules.write]
type = "ParquetOutput"
file = "ntuple.parquet"
columns = ["event", "n.n"]
strip_prefix = "n."
[paths]
all = ["n"]
[endpaths]
out = ["write"]
[analysis]
samples = {samples:?}
format = "csv"
[analysis.tables]
ntuple = "{{out}}/ntuple.parquet"
[analysis.queries]
count = "SELECT COUNT(*) AS events, MIN(n) > 0 AS nonempty FROM ntuple"
yields = "SELECT process, SUM(weight) AS y FROM events GROUP BY process ORDER BY process"
"#
        ),
    )
    .unwrap();
    let out = run_job(&config);
    assert_eq!(
        std::fs::read_to_string(out.join("queries/count.csv")).unwrap(),
        "events,nonempty\n50,true\n"
    );
    let yields = std::fs::read_to_string(out.join("queries/yields.csv")).unwrap();
    assert!(yields.starts_with("process,y\nhh4b,50.0\n"), "{yields}");
    // A mistake in [analysis] fails before any event is read.
    let bad = dir.path().join("bad.toml");
    let text_ok = std::fs::read_to_string(&config).unwrap();
    std::fs::write(
        &bad,
        text_ok.replace("format = \"csv\"", "format = \"xml\""),
    )
    .unwrap();
    let v = hh4b(&["validate", bad.to_str().unwrap()]);
    assert!(!v.status.success());
    assert!(text(&v).contains("unknown format 'xml'"), "{}", text(&v));
}

#[test]
fn btag_wp_finds_thresholds_on_toy_jets() {
    shared("models/sophonak4.onnx");
    let dir = tempfile::tempdir().unwrap();
    let o = hh4b(&[
        "btag-wp",
        "--events",
        "150",
        "--mistag",
        "0.1,0.01",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("mistag 0.1") && out.contains("reference"),
        "{out}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("btag_wp.json")).unwrap()).unwrap();
    let wps = json["working_points"].as_array().unwrap();
    // Tighter mistag, higher threshold, lower efficiency.
    let t = |i: usize| wps[i]["threshold"].as_f64().unwrap();
    let e = |i: usize| wps[i]["b_efficiency"].as_f64().unwrap();
    assert!(t(1) >= t(0) && e(1) <= e(0), "{json}");
    assert!(wps[0]["mistag"].as_f64().unwrap() <= 0.1);
    assert!(dir.path().join("btag_wp_roc.png").exists());
}

#[test]
fn one_job_over_several_samples_weights_each_from_the_samples_file() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("job.toml");
    std::fs::write(
        dir.path().join("samples.toml"),
        "luminosity_fb = 100\n\
         [[sample]]\nname = 'hh4b'\nfiles = ['{out}/ntuple/hh4b.parquet']\nxsec_pb = 0.03\nn_gen = 40\nkind = 'signal'\n\
         [[sample]]\nname = 'qcd'\nfiles = ['{out}/ntuple/qcd.parquet']\nxsec_pb = 2.0\nn_gen = 60\nkind = 'background'\n",
    )
    .unwrap();
    let samples = dir.path().join("samples.toml");
    std::fs::write(
        &config,
        r#"
[process]
name = "samples"
[source]
type = "ToySource"
samples = [{ process = "hh4b", events = 40 }, { process = "qcd", events = 60 }]
[modules.n]
type = "Multiplicity"
column = "part_px"
[modules.write]
type = "ParquetOutput"
file = "ntuple/{process}.parquet"
columns = ["event", "process", "n.n"]
strip_prefix = "n."
[paths]
all = ["n"]
[endpaths]
out = ["write"]
[analysis]
samples = "SAMPLES"
format = "csv"
[analysis.queries]
yields = "SELECT process, COUNT(*) AS events, ROUND(SUM(weight), 6) AS y FROM events GROUP BY process ORDER BY process"
"#
        .replace("SAMPLES", samples.to_str().unwrap()),
    )
    .unwrap();
    let out = run_job(&config);
    // Σw = σ·L·1000 (all generated events kept): hh4b 0.03·100·1000, qcd 2·100·1000.
    assert_eq!(
        std::fs::read_to_string(out.join("queries/yields.csv")).unwrap(),
        "process,events,y\nhh4b,40,3000.0\nqcd,60,200000.0\n"
    );
    // A samples file that does not parse fails `validate`, before any event is read.
    std::fs::write(&samples, "luminosity_fb = -1\n").unwrap();
    let v = hh4b(&["validate", config.to_str().unwrap()]);
    assert!(!v.status.success());
    assert!(text(&v).contains("samples.toml"), "{}", text(&v));
}
