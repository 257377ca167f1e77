//! SQL over the committed test ntuple (yields/scripts/make_fixture.py lists every event and the
//! windows it is in; samples.toml gives the weights hh4b 10, qcd 100, ttbar 500).

use hh4b_yields::{
    Catalog, Format, LooseWindow, SampleSet, ScanRequest, Strategy, plot_roc, plot_scan, render,
    roc_curves, scan,
};
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn catalog() -> Catalog {
    let mut c = Catalog::new(2).unwrap();
    let set = SampleSet::from_path(&fixtures().join("samples.toml")).unwrap();
    c.register_samples(&set).unwrap();
    c
}

fn csv(c: &Catalog, sql: &str) -> String {
    render(&c.sql("test", sql).unwrap(), Format::Csv).unwrap()
}

const ELLIPSE: &str = "in_ellipse(m1, m2, 125, 125, 15, 10)";

#[test]
fn yields_per_process_in_the_ellipse() {
    let c = catalog();
    let out = csv(
        &c,
        &format!(
            "SELECT process, COUNT(*) AS events, SUM(weight) AS yield FROM events \
             WHERE {ELLIPSE} GROUP BY process ORDER BY process"
        ),
    );
    assert_eq!(
        out,
        "process,events,yield\nhh4b,2,20.0\nqcd,3,300.0\nttbar,1,500.0\n"
    );
}

#[test]
fn circles_by_hand() {
    let c = catalog();
    // Looser QCD window: qcd events 0, 1, 2, 3, 5; the resolved circle: hh4b event 3 and qcd
    // event 5 (126, 124), 24.84 from (110, 105).
    assert_eq!(
        csv(
            &c,
            "SELECT event FROM qcd WHERE in_circle(m1, m2, 125, 125, 45) ORDER BY event"
        ),
        "event\n0\n1\n2\n3\n5\n"
    );
    assert_eq!(
        csv(
            &c,
            "SELECT process, event FROM events WHERE in_circle(m1, m2, 110, 105, 25) \
             ORDER BY process, event"
        ),
        "process,event\nhh4b,3\nqcd,5\n"
    );
}

#[test]
fn weights_come_from_the_samples_file() {
    let c = catalog();
    assert_eq!(
        csv(
            &c,
            "SELECT name, is_signal, weight, files FROM samples ORDER BY name"
        ),
        "name,is_signal,weight,files\nhh4b,true,10.0,1\nqcd,false,100.0,1\nttbar,false,500.0,1\n"
    );
    // The per-sample table keeps its own columns; the events view only the shared ones.
    assert_eq!(csv(&c, "SELECT SUM(n_top) AS n FROM ttbar"), "n\n4\n");
    let err = c
        .sql("view", "SELECT n_top FROM events")
        .unwrap_err()
        .to_string();
    assert!(err.contains("n_top"), "{err}");
}

#[test]
fn asimov_z_of_the_selected_yields() {
    let c = catalog();
    // s = 20, b = 800 in the ellipse: Z_A = √(2((s+b) ln(1 + s/b) − s)) = 0.7042.
    let out = csv(
        &c,
        &format!(
            "SELECT round(asimov_z(SUM(CASE WHEN is_signal THEN weight ELSE 0 END), \
             SUM(CASE WHEN is_signal THEN 0 ELSE weight END), 0), 4) AS z \
             FROM events WHERE {ELLIPSE}"
        ),
    );
    assert_eq!(out, "z\n0.7042\n");
}

fn request(loose: Option<LooseWindow>) -> ScanRequest {
    ScanRequest {
        table: "events".into(),
        score: "d_ens".into(),
        region: ELLIPSE.into(),
        selection: Some("path_p4j3b".into()),
        thresholds: vec![0.0, 0.9999],
        rel_unc_background: 0.0,
        min_background: 0.0,
        loose,
    }
}

#[test]
fn working_point_scan_by_hand() {
    let c = catalog();
    let result = scan(&c, &request(None)).unwrap();
    // D > 0: hh4b 2 events (20), qcd 3 (300), ttbar 1 (500). D > 0.9999: hh4b event 0 (the
    // 0.9999 one is not above), qcd event 1.
    let p = &result.points;
    assert_eq!((p[0].signal, p[0].background), (20.0, 800.0));
    assert_eq!((p[1].signal, p[1].background), (10.0, 100.0));
    assert_eq!(result.best.unwrap().threshold, 0.9999);
    assert!(result.transfer.is_none());
}

#[test]
fn qcd_from_the_loose_window_with_a_transfer_factor() {
    let c = catalog();
    let loose = LooseWindow {
        process: "qcd".into(),
        window: "in_circle(m1, m2, 125, 125, 45)".into(),
    };
    let result = scan(&c, &request(Some(loose))).unwrap();
    // QCD passing path_p4j3b in the circle: events 0, 1, 2, 5 (400); in the ellipse 0, 1, 5
    // (300): TF = 0.75. At D > 0.9999 the circle holds event 1 only: 100 × 0.75 = 75.
    let tf = result.transfer.unwrap();
    assert!((tf.value - 0.75).abs() < 1e-12);
    let qcd = result.processes.iter().find(|p| p.name == "qcd").unwrap();
    assert_eq!(qcd.passing, vec![300.0, 75.0]);
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("scan.png");
    plot_scan(&png, &result).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

#[test]
fn roc_curves_of_two_strategies() {
    let c = catalog();
    let strategies: Vec<Strategy> = [
        "ellipse=SELECT d_ens AS score, weight, is_signal FROM events WHERE in_ellipse(m1, m2, 125, 125, 15, 10)",
        "all=SELECT d_ens AS score, weight, is_signal FROM events",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect();
    let curves = roc_curves(&c, &strategies).unwrap();
    assert_eq!(curves.len(), 2);
    // The loosest point of "all" holds every event: s = 50, b = 6·100 + 2·500 = 1600.
    let loosest = &curves[1].points[0];
    assert_eq!(
        (loosest.signal.value, loosest.background.value),
        (50.0, 1600.0)
    );
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("roc.png");
    plot_roc(&png, &curves, Some(450.0)).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

/// DataFusion's planning crates are built at opt-level 0 (Cargo.toml), whose frames are large:
/// a WHERE of 400 ANDed terms overflowed the main thread's 8 MB until DataFusion's
/// `recursive_protection` was on, and one of 2 000 until queries ran on a thread of their own
/// (`Catalog::sql`); a test thread has 2 MB.
#[test]
fn a_where_of_two_thousand_terms_plans_and_runs() {
    let c = catalog();
    let every = csv(&c, "SELECT COUNT(*) AS n FROM events");
    let terms: Vec<String> = (0..2000).map(|k| format!("m1 > -{k}")).collect();
    let long = csv(
        &c,
        &format!(
            "SELECT COUNT(*) AS n FROM events WHERE {}",
            terms.join(" AND ")
        ),
    );
    assert_eq!(long, every);
    assert_ne!(every, "n\n0\n");
}

#[test]
fn bad_inputs_name_what_is_wrong() {
    let mut c = Catalog::new(1).unwrap();
    let missing = c
        .register_files("t", &["/nonexistent/*.parquet".to_string()])
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("no Parquet file matches '/nonexistent/*.parquet'"),
        "{missing}"
    );
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.parquet");
    std::fs::write(&junk, b"not parquet at all").unwrap();
    let corrupt = c
        .register_files("junk", &[junk.display().to_string()])
        .unwrap_err()
        .to_string();
    assert!(corrupt.contains("junk.parquet"), "{corrupt}");
    let c = catalog();
    let sql = c
        .sql("typo", "SELECT m3 FROM events")
        .unwrap_err()
        .to_string();
    assert!(
        sql.starts_with("query 'typo'") && sql.contains("m3"),
        "{sql}"
    );
    let unknown = scan(
        &c,
        &ScanRequest {
            score: "d_nope".into(),
            ..request(None)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(unknown.contains("d_nope"), "{unknown}");
}

/// A Parquet file of `process_index` and the ntupler's list-typed `gen_weight` (one list per
/// event) in `dir`, with the samples file that names it as the event weight.
fn ntupler_typed_sample(dir: &Path, weights: Vec<Option<Vec<Option<f32>>>>) -> SampleSet {
    use arrow::array::{Int32Array, ListArray};
    use arrow::datatypes::Float32Type;
    use arrow::record_batch::RecordBatch;
    use std::sync::Arc;
    let n = weights.len() as i32;
    let batch = RecordBatch::try_from_iter([
        (
            "process_index",
            Arc::new(Int32Array::from_iter_values(0..n)) as arrow::array::ArrayRef,
        ),
        (
            "gen_weight",
            Arc::new(ListArray::from_iter_primitive::<Float32Type, _, _>(weights)),
        ),
    ])
    .unwrap();
    let file = std::fs::File::create(dir.join("qcd.parquet")).unwrap();
    let mut writer = parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
    // σ·L / Σw = 1000 pb · 450 000 pb⁻¹ / 9e6 = 50 per unit of generator weight
    let samples = dir.join("samples.toml");
    std::fs::write(
        &samples,
        "luminosity_fb = 450\n[[sample]]\nname = 'qcd'\nfiles = ['qcd.parquet']\n\
         xsec_pb = 1000\nsum_weights = 9e6\nevent_weight = 'gen_weight'\nkind = 'background'\n",
    )
    .unwrap();
    SampleSet::from_path(&samples).unwrap()
}

#[test]
fn a_list_of_generator_weights_weighs_each_event_by_its_first() {
    let dir = tempfile::tempdir().unwrap();
    let set = ntupler_typed_sample(
        dir.path(),
        vec![Some(vec![Some(2.0), Some(7.0)]), Some(vec![Some(-1.0)])],
    );
    let mut c = Catalog::new(1).unwrap();
    c.register_samples(&set).unwrap();
    assert_eq!(
        csv(
            &c,
            "SELECT process_index, weight FROM events ORDER BY process_index"
        ),
        "process_index,weight\n0,100.0\n1,-50.0\n"
    );
}

#[test]
fn an_event_without_generator_weights_is_an_error_not_a_dropped_event() {
    let dir = tempfile::tempdir().unwrap();
    let set = ntupler_typed_sample(dir.path(), vec![Some(vec![Some(2.0)]), Some(vec![])]);
    let mut c = Catalog::new(1).unwrap();
    c.register_samples(&set).unwrap();
    let e = c
        .sql("sum", "SELECT SUM(weight) FROM events")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sample 'qcd'") && e.contains("event_weight 'gen_weight' is an empty list"),
        "{e}"
    );
}
