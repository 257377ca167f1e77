//! The main job's validation queries (configs/jetfree/correct.toml) on a small hand-made
//! ntuple, with the numbers worked out by hand below.

mod common;

use common::{hh4b_in, text};
use hh4b_framework::arrow::array::{ArrayRef, BooleanArray, Float32Array, RecordBatch};
use hh4b_framework::arrow::datatypes::{DataType, Field, Schema};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// One ntuple row: jetfree, d, d_qcd, m1, m2.
type Row = (bool, f32, f32, f32, f32);

fn write_ntuple(path: &Path, rows: &[Row]) {
    let schema = Arc::new(Schema::new(vec![
        Field::new("jetfree", DataType::Boolean, false),
        Field::new("d", DataType::Float32, false),
        Field::new("d_qcd", DataType::Float32, false),
        Field::new("m1", DataType::Float32, false),
        Field::new("m2", DataType::Float32, false),
    ]));
    let f32s = |f: fn(&Row) -> f32| -> ArrayRef {
        Arc::new(Float32Array::from(rows.iter().map(f).collect::<Vec<_>>()))
    };
    let columns: Vec<ArrayRef> = vec![
        Arc::new(BooleanArray::from(
            rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        )),
        f32s(|r| r.1),
        f32s(|r| r.2),
        f32s(|r| r.3),
        f32s(|r| r.4),
    ];
    let batch = RecordBatch::try_new(schema.clone(), columns).unwrap();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let file = std::fs::File::create(path).unwrap();
    let mut writer = parquet::arrow::ArrowWriter::try_new(file, schema, None).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
}

/// Weights σ·BR·L/N_gen of configs/jetfree/samples.toml (450 fb⁻¹ = 450 000 pb⁻¹).
fn weight(process: &str) -> f64 {
    let (xsec, br, n_gen) = match process {
        "hh4b" => (0.03105, 0.3392, 12_000.0),
        "zh4b" => (0.88, 0.08806, 8_000.0),
        "ttbar" => (984.0, 0.457, 12_000.0),
        "qcd" => (20_000.0, 1.0, 1_200_000.0),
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

    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/jetfree/correct.toml");
    let o = hh4b_in(
        dir.path(),
        &[
            "yields",
            "--config",
            config.to_str().unwrap(),
            "--query",
            "d_vs_d_qcd",
            "--format",
            "csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: HashMap<(String, String), HashMap<&str, String>> = lines
        .map(|l| {
            let cells: Vec<String> = l.split(',').map(String::from).collect();
            let row: HashMap<&str, String> = header.iter().copied().zip(cells.clone()).collect();
            ((cells[0].clone(), cells[1].clone()), row)
        })
        .collect();
    // Efficiencies 0.1 and 0.3 of the 10 hh4b events in the ellipse: the 1st and 3rd highest
    // values, D ≥ 0.99 and ≥ 0.97, D_QCD ≥ 0.99 and ≥ 0.97.
    // Kept (events × weight):      D at 0.1   D_QCD at 0.1   D at 0.3   D_QCD at 0.3
    //   hh4b                        1          1              3          3
    //   qcd (0.995|0.5, 0.975|0.98, 0.5|0.995)  1   1         2          2
    //   ttbar (0.999|0.2, 0.2|0.2)  1          0              1          0
    //   zh4b (0.98|0.98)            0          0              1          1
    let (w_h, w_q, w_t, w_z) = (
        weight("hh4b"),
        weight("qcd"),
        weight("ttbar"),
        weight("zh4b"),
    );
    let expect = [
        ("0.1", "hh4b", w_h, None, w_h, None),
        ("0.1", "qcd", w_q, Some(w_q / (w_q + w_t)), w_q, Some(1.0)),
        ("0.1", "ttbar", w_t, Some(w_t / (w_q + w_t)), 0.0, Some(0.0)),
        ("0.1", "zh4b", 0.0, Some(0.0), 0.0, Some(0.0)),
        ("0.3", "hh4b", 3.0 * w_h, None, 3.0 * w_h, None),
        (
            "0.3",
            "qcd",
            2.0 * w_q,
            Some(2.0 * w_q / (2.0 * w_q + w_t + w_z)),
            2.0 * w_q,
            Some(2.0 * w_q / (2.0 * w_q + w_z)),
        ),
        (
            "0.3",
            "ttbar",
            w_t,
            Some(w_t / (2.0 * w_q + w_t + w_z)),
            0.0,
            Some(0.0),
        ),
        (
            "0.3",
            "zh4b",
            w_z,
            Some(w_z / (2.0 * w_q + w_t + w_z)),
            w_z,
            Some(w_z / (2.0 * w_q + w_z)),
        ),
    ];
    assert_eq!(rows.len(), expect.len(), "{csv}");
    let number = |row: &HashMap<&str, String>, key: &str| row[key].parse::<f64>().ok();
    for (eff, process, by_d, share_d, by_q, share_q) in expect {
        let row = &rows[&(eff.to_string(), process.to_string())];
        let close = |got: Option<f64>, want: f64, digits: i32| {
            got.is_some_and(|g| (g - want).abs() <= 0.5 * 10f64.powi(-digits) + 1e-9 * want)
        };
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
