//! End-to-end tests of the mass chain through the `hh4b` binary: `hh4b fit-masses`, the
//! `configs/massfit.toml` chain (histograms, plots, correction JSON), and the diagonal
//! correction derived in one run and applied in another.

use hh4b_framework::arrow::array::{
    Array, ArrayRef, AsArray, FixedSizeListArray, Float32Array, RecordBatch,
};
use hh4b_framework::arrow::datatypes::{DataType, Field, Float32Type};
use hh4b_framework::harness::{BatchBuilder, configure, configure_in, context};
use hh4b_framework::{EventBatch, Output, Source};
use hh4b_modules::io::{ParquetOutput, ParquetSource};
use std::path::{Path, PathBuf};
use std::process::{Command, Output as Ran};
use std::sync::Arc;

fn hh4b(args: &[&str]) -> Ran {
    Command::new(env!("CARGO_BIN_EXE_hh4b"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("hh4b runs")
}

fn text(o: &Ran) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A small deterministic generator (xorshift), so the test needs no random-number crate.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Cell centre (GeV) of grid cell `i` (16 cells of 10 GeV from 40 GeV).
fn centre(i: usize) -> f64 {
    45.0 + 10.0 * i as f64
}

/// The 136 mass-class scores of a symmetric density `f`: class (i ≤ j) covers cell (i, j)
/// and, off the diagonal, its mirror too; scaled so they sum to `d`.
fn scores_of(f: impl Fn(f64, f64) -> f64, d: f64) -> Vec<f32> {
    let mut s = Vec::with_capacity(136);
    for i in 0..16 {
        for j in i..16 {
            let v = f(centre(i), centre(j));
            s.push(if i == j { v } else { 2.0 * v });
        }
    }
    let total: f64 = s.iter().sum();
    s.iter().map(|v| (v / total * d) as f32).collect()
}

/// A round Gaussian at (a, b) and its mirror over a flat floor.
fn blob(a: f64, b: f64, sigma: f64) -> impl Fn(f64, f64) -> f64 {
    move |x, y| {
        let g =
            |p: f64, q: f64| (-((x - p).powi(2) + (y - q).powi(2)) / (2.0 * sigma * sigma)).exp();
        g(a, b) + g(b, a) + 0.01
    }
}

/// One event of a scores file.
struct ScoreEvent {
    process: &'static str,
    weight: f32,
    scores: Vec<f32>,
}

/// Writes events to Parquet with the framework's own output: `event`, `process`, `weight`
/// and `scores` as FixedSizeList<Float32, 138> (136 mass classes, QCD, other).
fn write_scores(path: &Path, events: &[ScoreEvent]) {
    let mut flat = Vec::with_capacity(events.len() * 138);
    for e in events {
        let d: f32 = e.scores.iter().sum();
        flat.extend(&e.scores);
        flat.extend([1.0 - d, 0.0]);
    }
    let item = Arc::new(Field::new("item", DataType::Float32, true));
    let scores = FixedSizeListArray::new(item, 138, Arc::new(Float32Array::from(flat)), None);
    let n = events.len();
    let batch = BatchBuilder::new(n)
        .i64("event", &(0..n as i64).collect::<Vec<_>>())
        .utf8(
            "process",
            &events.iter().map(|e| e.process).collect::<Vec<_>>(),
        )
        .f32(
            "weight",
            &events.iter().map(|e| e.weight).collect::<Vec<_>>(),
        )
        .column("scores", Arc::new(scores) as ArrayRef)
        .build()
        .to_record_batch()
        .unwrap();
    write_batch(path, &batch);
}

fn write_batch(path: &Path, batch: &RecordBatch) {
    let dir = path.parent().unwrap();
    let name = path.file_name().unwrap().to_str().unwrap();
    let mut out: ParquetOutput = configure_in(&format!("file = '{name}'"), &context(dir)).unwrap();
    out.open(batch.schema()).unwrap();
    out.write(batch).unwrap();
    out.commit().unwrap();
}

/// All rows of a Parquet file, read with the framework's source.
fn read(path: &Path) -> EventBatch {
    let mut source: ParquetSource = configure(&format!("files = ['{}']", path.display())).unwrap();
    let pending = source.next_batch(1 << 20).unwrap().unwrap();
    EventBatch::from_record_batch(&pending.materialize().unwrap())
}

fn json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap()
}

#[test]
fn fit_masses_writes_plain_columns_per_row() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.parquet");
    let rows: Vec<Vec<f32>> = vec![
        scores_of(blob(123.0, 97.0, 12.0), 0.8),
        scores_of(blob(70.0, 150.0, 10.0), 0.9),
        vec![f32::NAN; 136],
        scores_of(blob(80.0, 180.0, 8.0), 0.7)[..100].to_vec(),
    ];
    let refs: Vec<&[f32]> = rows.iter().map(Vec::as_slice).collect();
    let batch = BatchBuilder::new(refs.len())
        .list_f32("part_scores", &refs)
        .build();
    write_batch(&input, &batch.to_record_batch().unwrap());
    let output = dir.path().join("sub").join("masses.parquet");
    std::fs::create_dir_all(output.parent().unwrap()).unwrap();
    let args = [
        "fit-masses",
        input.to_str().unwrap(),
        "-o",
        output.to_str().unwrap(),
    ];
    let o = hh4b(&[&args[..], &["--column", "part_scores", "--threads", "2"]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("fitted 4 rows (converged 2, invalid_scores 2)"),
        "{}",
        text(&o)
    );
    let out = read(&output);
    let names: Vec<&str> = out.column_names().collect();
    assert_eq!(
        names,
        ["m1", "m2", "status", "chi2", "maxbin_m1", "maxbin_m2"]
    );
    let m1 = out.primitive::<Float32Type>("m1").unwrap();
    let m2 = out.primitive::<Float32Type>("m2").unwrap();
    assert!(
        (m1[0] - 97.0).abs() < 2.0 && (m2[0] - 123.0).abs() < 2.0,
        "{m1:?} {m2:?}"
    );
    assert!(
        (m1[1] - 70.0).abs() < 2.0 && (m2[1] - 150.0).abs() < 2.0,
        "{m1:?} {m2:?}"
    );
    assert!(m1.iter().chain(m2).all(|m| m.is_finite()));
    let status = out.column("status").unwrap().as_string::<i32>().clone();
    assert_eq!(status.value(2), "invalid_scores");
    assert_eq!(out.primitive::<Float32Type>("maxbin_m1").unwrap()[0], 95.0);
    // The work directory is gone; a missing column is an error naming it.
    let left: Vec<PathBuf> = std::fs::read_dir(output.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(left, [output.clone()]);
    let o = hh4b(&[&args[..], &["--column", "nope"]].concat());
    assert!(!o.status.success());
    assert!(text(&o).contains("nope"), "{}", text(&o));
}

/// QCD-like events: broad blobs whose estimates pile up near the diagonal while their summed
/// p(m1, m2) spreads across it; a few signal-like narrow peaks at (125, 125).
fn qcd_like(n: usize, seed: u64) -> Vec<ScoreEvent> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|k| {
            if k % 10 == 0 {
                let f = blob(125.0 + 4.0 * (rng.uniform() - 0.5), 125.0, 8.0);
                return ScoreEvent {
                    process: "hh4b",
                    weight: 0.1,
                    scores: scores_of(f, 0.95),
                };
            }
            let sigma = 15.0 + 15.0 * rng.uniform();
            let m = 60.0 + 120.0 * rng.uniform();
            let split = 30.0 * rng.uniform();
            let f = blob(m - 0.5 * split, m + 0.5 * split, sigma);
            ScoreEvent {
                process: "qcd",
                weight: 1.0,
                scores: scores_of(f, rng.uniform()),
            }
        })
        .collect()
}

/// Share of the points in diagonal 10 GeV cells of the 40–200 GeV grid.
fn diagonal_share(m1: &[f32], m2: &[f32]) -> f64 {
    let cell = |m: f32| ((40.0..200.0).contains(&m)).then(|| ((m - 40.0) / 10.0) as usize);
    let diag = m1
        .iter()
        .zip(m2)
        .filter(|(a, b)| cell(**a).is_some() && cell(**a) == cell(**b))
        .count();
    diag as f64 / m1.len() as f64
}

#[test]
fn chain_writes_plots_and_a_correction_that_removes_the_diagonal_over_density() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scores.parquet");
    let events = qcd_like(2000, 11);
    write_scores(&input, &events);
    let files = format!("source.files=[\"{}\"]", input.display());
    let derived = dir.path().join("derive");
    let o = hh4b(&[
        "run",
        "configs/massfit.toml",
        "-s",
        &files,
        "--out",
        derived.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "correction.json",
        "masses.parquet",
        "plane.json",
        "plane_qcd.png",
        "plane_hh4b.png",
        "maxbin_plane_qcd.png",
        "summed_p.json",
        "summed_p_qcd.png",
        "h_m1.json",
        "h_m1.png",
        "h_d.png",
    ] {
        let len = std::fs::metadata(derived.join(f))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 100, "{f} missing or empty");
    }
    // The mass plane holds every event once, split by process; the signal sits at (125, 125).
    let plane = json(&derived.join("plane.json"));
    assert_eq!(plane["processes"]["qcd"]["entries"], 1800);
    let hh = &plane["processes"]["hh4b"];
    assert!(
        (hh["sum_weights"].as_f64().unwrap() - 20.0).abs() < 1e-6,
        "{hh}"
    );
    let cell = &hh["values"][(125 - 40) / 5][(125 - 40) / 5];
    assert!(cell.as_f64().unwrap() > 2.0, "signal cell {cell}");

    // The target: the diagonal share of the summed p of the QCD events.
    let summed = json(&derived.join("summed_p.json"));
    let values = summed["processes"]["qcd"]["values"].as_array().unwrap();
    let cell = |i: usize, j: usize| values[i][j].as_f64().unwrap();
    let total: f64 = (0..16)
        .flat_map(|i| (0..16).map(move |j| (i, j)))
        .map(|(i, j)| cell(i, j))
        .sum();
    let target = (0..16).map(|i| cell(i, i)).sum::<f64>() / total;

    let correction = derived.join("correction.json");
    let applied = dir.path().join("apply");
    let set_file = format!("modules.corrected.file={}", correction.display());
    let o = hh4b(&[
        "run",
        "configs/massfit_apply.toml",
        "-s",
        &files,
        "-s",
        &set_file,
        "--out",
        applied.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(applied.join("plane_qcd.png").exists());
    let masses = read(&applied.join("masses.parquet"));
    let qcd: Vec<usize> = {
        let p = masses.column("process").unwrap().as_string::<i32>().clone();
        (0..p.len()).filter(|&i| p.value(i) == "qcd").collect()
    };
    let pick = |name: &str| -> Vec<f32> {
        let v = masses.primitive::<Float32Type>(name).unwrap();
        qcd.iter().map(|&i| v[i]).collect()
    };
    let before = diagonal_share(&pick("fit.m1"), &pick("fit.m2"));
    let after = diagonal_share(&pick("corrected.m1"), &pick("corrected.m2"));
    println!("diagonal share: summed p {target:.3}, before {before:.3}, after {after:.3}");
    assert!(
        before > 1.5 * target,
        "the fitted masses must show the pile-up"
    );
    assert!(
        (after - target).abs() < 0.3 * target,
        "after {after:.3} vs target {target:.3}"
    );
    let (m1, m2, c1, c2) = (
        pick("fit.m1"),
        pick("fit.m2"),
        pick("corrected.m1"),
        pick("corrected.m2"),
    );
    for k in 0..m1.len() {
        // The shift is perpendicular to the diagonal: the mean mass is kept.
        assert!(((c1[k] + c2[k]) - (m1[k] + m2[k])).abs() < 1e-3);
    }

    // A missing correction file stops the apply job before the first event, naming the file.
    let o = hh4b(&[
        "run",
        "configs/massfit_apply.toml",
        "-s",
        &files,
        "-s",
        "modules.corrected.file=nowhere.json",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("nowhere.json"), "{}", text(&o));
}
