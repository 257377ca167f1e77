//! The main job's validation queries (configs/jetfree/correct.toml) on small hand-made
//! ntuples, with the numbers worked out by hand below.

mod common;

use common::{hh4b_in, text, write_columns};
use hh4b_framework::arrow::array::{ArrayRef, BooleanArray, Float32Array, Int32Array};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One ntuple row of the D against D_QCD test: jetfree, d, d_qcd, m1, m2.
type Row = (bool, f32, f32, f32, f32);

fn bools<T>(rows: &[T], f: impl Fn(&T) -> bool) -> ArrayRef {
    Arc::new(BooleanArray::from(rows.iter().map(f).collect::<Vec<_>>()))
}

fn floats<T>(rows: &[T], f: impl Fn(&T) -> Option<f32>) -> ArrayRef {
    Arc::new(Float32Array::from(rows.iter().map(f).collect::<Vec<_>>()))
}

fn write_ntuple(path: &Path, rows: &[Row]) {
    write_columns(
        path,
        vec![
            ("jetfree", bools(rows, |r| r.0)),
            ("d", floats(rows, |r| Some(r.1))),
            ("d_qcd", floats(rows, |r| Some(r.2))),
            ("m1", floats(rows, |r| Some(r.3))),
            ("m2", floats(rows, |r| Some(r.4))),
        ],
    );
}

/// The main job's analysis config, read from where the tests run.
fn correct_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/jetfree/correct.toml")
}

/// `hh4b yields --config correct.toml --query NAME --format csv` in `dir`: the CSV's rows as
/// maps from column to cell, and the whole output for messages.
fn query_rows(dir: &Path, query: &str) -> (Vec<HashMap<String, String>>, String) {
    let config = correct_config();
    let o = hh4b_in(
        dir,
        &[
            "yields",
            "--config",
            config.to_str().unwrap(),
            "--query",
            query,
            "--format",
            "csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = String::from_utf8_lossy(&o.stdout).into_owned();
    // A ROC's summary line comes first; the table starts at its header.
    let mut lines = csv.lines().skip_while(|l| !l.contains(','));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect();
    (rows, text(&o))
}

/// Whether `got` is `want` to `digits` decimals (the queries round).
fn close(got: Option<f64>, want: f64, digits: i32) -> bool {
    got.is_some_and(|g| (g - want).abs() <= 0.5 * 10f64.powi(-digits) + 1e-9 * want.abs())
}

/// Weights σ·BR·L/N_gen of configs/jetfree/samples.toml (450 fb⁻¹ = 450 000 pb⁻¹).
fn weight(process: &str) -> f64 {
    let (xsec, br, n_gen) = match process {
        "hh4b" => (0.03105, 0.3392, 12_000.0),
        "zh4b" => (0.88, 0.08806, 8_000.0),
        "ttbar" => (984.0, 0.457, 12_000.0),
        "qcd" => (20_000.0, 1.0, 12_000_000.0),
        other => panic!("{other}"),
    };
    xsec * br * 450_000.0 / n_gen
}

#[test]
fn d_against_d_qcd_keeps_what_the_thresholds_say() {
    let dir = tempfile::tempdir().unwrap();
    let ntuple = dir.path().join("out/correct/ntuple");
    let h = (125.0, 125.0);
    let hh: Vec<Row> = (0..10)
        // In the ellipse: D falls 0.99 … 0.90 while D_QCD rises 0.90 … 0.99.
        .map(|i| {
            (
                true,
                0.99 - 0.01 * i as f32,
                0.90 + 0.01 * i as f32,
                h.0,
                h.1,
            )
        })
        // Outside the ellipse: no say in the thresholds.
        .chain([(true, 1.0, 1.0, 60.0, 60.0)])
        .collect();
    write_ntuple(&ntuple.join("hh4b.parquet"), &hh);
    write_ntuple(
        &ntuple.join("qcd.parquet"),
        &[
            (true, 0.995, 0.5, h.0, h.1),
            (true, 0.975, 0.98, h.0, h.1),
            (true, 0.5, 0.995, h.0, h.1),
            // Not selected: counted nowhere.
            (false, 1.0, 1.0, h.0, h.1),
        ],
    );
    write_ntuple(
        &ntuple.join("ttbar.parquet"),
        &[(true, 0.999, 0.2, h.0, h.1), (true, 0.2, 0.2, h.0, h.1)],
    );
    // Outside the ellipse: no row.
    write_ntuple(
        &ntuple.join("zz4b.parquet"),
        &[(true, 0.999, 0.999, 91.0, 91.0)],
    );
    write_ntuple(
        &ntuple.join("zh4b.parquet"),
        &[(true, 0.98, 0.98, h.0, h.1)],
    );

    let (table, csv) = query_rows(dir.path(), "d_vs_d_qcd");
    assert!(
        dir.path().join("out/correct/d_vs_d_qcd.png").exists(),
        "{csv}"
    );
    let rows: HashMap<(String, String), HashMap<String, String>> = table
        .into_iter()
        .map(|row| {
            (
                (row["hh4b_efficiency"].clone(), row["process"].clone()),
                row,
            )
        })
        .collect();
    // Efficiencies 0.1, 0.3, 0.5, 0.7 and 0.9 of the 10 hh4b events in the ellipse: the 1st,
    // 3rd, 5th, 7th and 9th highest values, D and D_QCD ≥ 0.99, 0.97, 0.95, 0.93, 0.91.
    // Kept (events × weight):      D at 0.1   D_QCD at 0.1   D at 0.3 … 0.9  D_QCD at 0.3 … 0.9
    //   hh4b                        1          1              3, 5, 7, 9      3, 5, 7, 9
    //   qcd (0.995|0.5, 0.975|0.98, 0.5|0.995)  1   1         2              2
    //   ttbar (0.999|0.2, 0.2|0.2)  1          0              1              0
    //   zh4b (0.98|0.98)            0          0              1              1
    let (w_h, w_q, w_t, w_z) = (
        weight("hh4b"),
        weight("qcd"),
        weight("ttbar"),
        weight("zh4b"),
    );
    let at_least_0_3 = |eff: &'static str, hh4b: f64| {
        [
            (eff, "hh4b", hh4b * w_h, None, hh4b * w_h, None),
            (
                eff,
                "qcd",
                2.0 * w_q,
                Some(2.0 * w_q / (2.0 * w_q + w_t + w_z)),
                2.0 * w_q,
                Some(2.0 * w_q / (2.0 * w_q + w_z)),
            ),
            (
                eff,
                "ttbar",
                w_t,
                Some(w_t / (2.0 * w_q + w_t + w_z)),
                0.0,
                Some(0.0),
            ),
            (
                eff,
                "zh4b",
                w_z,
                Some(w_z / (2.0 * w_q + w_t + w_z)),
                w_z,
                Some(w_z / (2.0 * w_q + w_z)),
            ),
        ]
    };
    let expect: Vec<_> = [
        ("0.1", "hh4b", w_h, None, w_h, None),
        ("0.1", "qcd", w_q, Some(w_q / (w_q + w_t)), w_q, Some(1.0)),
        ("0.1", "ttbar", w_t, Some(w_t / (w_q + w_t)), 0.0, Some(0.0)),
        ("0.1", "zh4b", 0.0, Some(0.0), 0.0, Some(0.0)),
    ]
    .into_iter()
    .chain(at_least_0_3("0.3", 3.0))
    .chain(at_least_0_3("0.5", 5.0))
    .chain(at_least_0_3("0.7", 7.0))
    .chain(at_least_0_3("0.9", 9.0))
    .collect();
    assert_eq!(rows.len(), expect.len(), "{csv}");
    let number = |row: &HashMap<String, String>, key: &str| row[key].parse::<f64>().ok();
    for (eff, process, by_d, share_d, by_q, share_q) in expect {
        let row = &rows[&(eff.to_string(), process.to_string())];
        assert!(
            close(number(row, "yield_d"), by_d, 4),
            "{process} at {eff}: {csv}"
        );
        assert!(
            close(number(row, "yield_d_qcd"), by_q, 4),
            "{process} at {eff}: {csv}"
        );
        for (key, want) in [
            ("background_share_d", share_d),
            ("background_share_d_qcd", share_q),
        ] {
            match want {
                None => assert_eq!(number(row, key), None, "{process} {key}: {csv}"),
                Some(w) => assert!(close(number(row, key), w, 3), "{process} {key}: {csv}"),
            }
        }
    }
}

/// One event of the ROC and boost tests, with every column their queries read.
#[derive(Clone, Copy)]
struct Event {
    jetfree: bool,
    resolved: bool,
    boosted: bool,
    d: f32,
    m: (f32, f32),
    maxbin: (f32, f32),
    boost_pt: Option<f32>,
    n_bhadrons: i32,
    boosted_m: (f32, f32),
    boosted_score: Option<f32>,
}

/// A jet-free event with D = `d` at (125, 125) in both the fitted masses and the max-bin
/// cell, four b hadrons and no boost proxy; the tests change what they need.
fn jetfree(d: f32) -> Event {
    Event {
        jetfree: true,
        resolved: false,
        boosted: false,
        d,
        m: (125.0, 125.0),
        maxbin: (125.0, 125.0),
        boost_pt: None,
        n_bhadrons: 4,
        boosted_m: (0.0, 0.0),
        boosted_score: None,
    }
}

/// Writes `events` of each process (all five of samples.toml, empty where not given) as the
/// main job's pass 2 does, under `dir`/out/correct/ntuple.
fn write_events(dir: &Path, events: &[(&str, Vec<Event>)]) {
    for process in ["hh4b", "zz4b", "zh4b", "ttbar", "qcd"] {
        let rows: &[Event] = events
            .iter()
            .find(|(p, _)| *p == process)
            .map_or(&[], |(_, e)| e);
        let path = dir.join(format!("out/correct/ntuple/{process}.parquet"));
        write_columns(
            &path,
            vec![
                ("jetfree", bools(rows, |e| e.jetfree)),
                ("resolved", bools(rows, |e| e.resolved)),
                ("boosted", bools(rows, |e| e.boosted)),
                ("d", floats(rows, |e| Some(e.d))),
                ("m1", floats(rows, |e| Some(e.m.0))),
                ("m2", floats(rows, |e| Some(e.m.1))),
                ("maxbin_m1", floats(rows, |e| Some(e.maxbin.0))),
                ("maxbin_m2", floats(rows, |e| Some(e.maxbin.1))),
                ("boost_pt", floats(rows, |e| e.boost_pt)),
                (
                    "n_bhadrons",
                    Arc::new(Int32Array::from(
                        rows.iter().map(|e| e.n_bhadrons).collect::<Vec<_>>(),
                    )),
                ),
                ("boosted_m1", floats(rows, |e| Some(e.boosted_m.0))),
                ("boosted_m2", floats(rows, |e| Some(e.boosted_m.1))),
                ("boosted_score", floats(rows, |e| e.boosted_score)),
                ("resolved_m1", floats(rows, |_| Some(0.0))),
                ("resolved_m2", floats(rows, |_| Some(0.0))),
                ("resolved_score", floats(rows, |_| None)),
            ],
        );
    }
}

/// An event with the boost proxy `pt` and `n` b hadrons.
fn boosted_by(d: f32, pt: f32, n: i32) -> Event {
    Event {
        boost_pt: Some(pt),
        n_bhadrons: n,
        ..jetfree(d)
    }
}

#[test]
fn boost_shapes_are_normalised_per_process_above_140_gev() {
    let dir = tempfile::tempdir().unwrap();
    write_events(
        dir.path(),
        &[
            (
                "hh4b",
                vec![
                    // Bins of 40 GeV from 140: 150, 170 → [140, 180); 260 → [260, 300);
                    // 900 → the last bin, [500, ∞); 130 is below 140: left out.
                    boosted_by(0.9, 150.0, 4),
                    boosted_by(0.9, 170.0, 4),
                    boosted_by(0.9, 260.0, 4),
                    boosted_by(0.9, 900.0, 6),
                    boosted_by(0.9, 130.0, 4),
                ],
            ),
            (
                "qcd",
                vec![
                    boosted_by(0.9, 150.0, 4),
                    // Five b hadrons, or not jet-free: left out.
                    boosted_by(0.9, 155.0, 5),
                    Event {
                        jetfree: false,
                        ..boosted_by(0.9, 145.0, 4)
                    },
                    boosted_by(0.9, 300.0, 4),
                ],
            ),
            ("zz4b", vec![boosted_by(0.9, 200.0, 4)]),
            // ttbar is not among the processes; zh4b has no b-hadron pair (null).
            ("ttbar", vec![boosted_by(0.9, 150.0, 4)]),
            ("zh4b", vec![jetfree(0.9)]),
        ],
    );
    let (rows, out) = query_rows(dir.path(), "boost_shapes");
    assert!(
        dir.path().join("out/correct/boost_shapes.png").exists(),
        "{out}"
    );
    // Per process the weights are equal, so a fraction is n / N and its error √n / N.
    let expect = [
        ("hh4b", "140", 2, 0.5, 2f64.sqrt() / 4.0),
        ("hh4b", "260", 1, 0.25, 0.25),
        ("hh4b", "500", 1, 0.25, 0.25),
        ("qcd", "140", 1, 0.5, 0.5),
        ("qcd", "300", 1, 0.5, 0.5),
        ("zz4b", "180", 1, 1.0, 1.0),
    ];
    assert_eq!(rows.len(), expect.len(), "{out}");
    for (row, (process, pt_low, events, fraction, error)) in rows.iter().zip(expect) {
        assert_eq!(
            (row["process"].as_str(), row["pt_low"].as_str()),
            (process, pt_low),
            "{out}"
        );
        assert_eq!(row["events"], events.to_string(), "{out}");
        let number = |key: &str| row[key].parse::<f64>().ok();
        assert!(close(number("fraction"), fraction, 4), "{out}");
        assert!(close(number("error"), error, 4), "{out}");
        assert_eq!(
            row["pt_centre"].parse::<f64>().unwrap(),
            row["pt_low"].parse::<f64>().unwrap() + 20.0
        );
    }
}

/// The backgrounds of a ROC's matched-signal table, per strategy column, row by row; an empty
/// cell (a strategy without a curve) is None.
fn backgrounds(rows: &[HashMap<String, String>], column: &str) -> Vec<Option<f64>> {
    rows.iter().map(|r| r[column].parse::<f64>().ok()).collect()
}

#[test]
fn d_in_boost_intervals_and_the_boosted_baseline_in_the_highest() {
    let dir = tempfile::tempdir().unwrap();
    let in_circle = |d: f32, pt: f32, score: f32| Event {
        boosted: true,
        boosted_m: (125.0, 115.0),
        boosted_score: Some(score),
        ..boosted_by(d, pt, 4)
    };
    write_events(
        dir.path(),
        &[
            (
                "hh4b",
                vec![
                    boosted_by(0.9, 150.0, 4),
                    boosted_by(0.8, 170.0, 4),
                    boosted_by(0.7, 260.0, 4),
                    in_circle(0.6, 900.0, 1.5),
                ],
            ),
            (
                "qcd",
                vec![
                    boosted_by(0.85, 150.0, 4),
                    // Five b hadrons: not in the QCD sample, although D = 0.99 would pass.
                    boosted_by(0.99, 155.0, 5),
                    // Nothing of QCD between 200 and 300 GeV: that interval has no curve.
                    in_circle(0.65, 300.0, 1.7),
                    // Outside the boosted window: in its sample with no score.
                    Event {
                        boosted_m: (60.0, 60.0),
                        boosted_score: Some(1.9),
                        ..in_circle(0.1, 400.0, 1.9)
                    },
                ],
            ),
        ],
    );
    let (rows, out) = query_rows(dir.path(), "roc_boost");
    assert!(
        out.contains("no curve for d_200_300: no background events"),
        "{out}"
    );
    assert!(
        dir.path().join("out/correct/roc_boost.png").exists(),
        "{out}"
    );
    // The loosest signal yields: 2 w_h (140–200), 1 w_h (≥ 300, both), so the targets are
    // 0.25, 0.5, 0.75 of w_h. Each reaches them at its tightest threshold with the signal of
    // one event: D ≥ 0.9 keeps no QCD (0.85) in 140–200; D ≥ 0.6 keeps the QCD event at 0.65
    // above 300; the boosted score ≥ 1.5 keeps the QCD event at 1.7 in its window (the one
    // outside it, at 1.9, has no score).
    let w_q = weight("qcd");
    let w_h = weight("hh4b");
    let signal = backgrounds(&rows, "signal");
    for (got, f) in signal.iter().zip([0.25, 0.5, 0.75]) {
        assert!((got.unwrap() / (f * w_h) - 1.0).abs() < 1e-3, "{out}");
    }
    assert_eq!(
        backgrounds(&rows, "background_d_140_200"),
        [Some(0.0); 3],
        "{out}"
    );
    assert_eq!(
        backgrounds(&rows, "background_d_200_300"),
        [None; 3],
        "{out}"
    );
    for column in ["background_d_300_up", "background_boosted_300_up"] {
        for b in backgrounds(&rows, column) {
            assert!(close(b, w_q, 6), "{column}: {out}");
        }
    }
}

#[test]
fn the_max_bin_baseline_keeps_three_diagonal_cells() {
    let dir = tempfile::tempdir().unwrap();
    let maxbin = |d: f32, m: (f32, f32), cell: (f32, f32)| Event {
        m,
        maxbin: cell,
        ..jetfree(d)
    };
    let (h, outside) = ((125.0, 125.0), (60.0, 60.0));
    write_events(
        dir.path(),
        &[
            (
                "hh4b",
                vec![
                    maxbin(0.9, h, (125.0, 125.0)),
                    // Off the diagonal: not in the max-bin window.
                    maxbin(0.8, h, (115.0, 135.0)),
                    // Outside the ellipse, in the max-bin window.
                    maxbin(0.7, outside, (135.0, 135.0)),
                ],
            ),
            (
                "qcd",
                vec![
                    maxbin(0.85, h, (125.0, 125.0)),
                    // The cell [140, 150]²: not one of the three.
                    maxbin(0.95, outside, (145.0, 145.0)),
                    maxbin(0.75, h, (115.0, 115.0)),
                ],
            ),
        ],
    );
    let (rows, out) = query_rows(dir.path(), "roc");
    // No event is resolved or boosted: those two strategies have no curve, the others do.
    assert!(
        out.contains("no curve for resolved: no signal events")
            && out.contains("no curve for boosted: no signal events"),
        "{out}"
    );
    // Both reach 2 w_h at their loosest (jet-free: 0.9, 0.8 in the ellipse; max-bin: 0.9,
    // 0.7), so the targets are 0.5, 1 and 1.5 w_h. At 0.5 and 1 w_h each keeps one hh4b event
    // (D ≥ 0.9) and no QCD. At 1.5 w_h the jet-free D ≥ 0.8 keeps the QCD event at 0.85 in the
    // ellipse; the max-bin D ≥ 0.7 keeps both QCD events in its cells (0.85, 0.75).
    let w_q = weight("qcd");
    let jetfree = backgrounds(&rows, "background_jetfree");
    let max_bin = backgrounds(&rows, "background_maxbin");
    assert_eq!(jetfree[..2], [Some(0.0); 2], "{out}");
    assert_eq!(max_bin[..2], [Some(0.0); 2], "{out}");
    assert!(close(jetfree[2], w_q, 6), "{out}");
    assert!(close(max_bin[2], 2.0 * w_q, 6), "{out}");
}
