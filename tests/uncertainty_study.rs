//! `configs/uncertainty_ntuple.toml` as the README runs it, after the main job: from the root
//! of a copy of the repository, reading the main job's per-process ntuples from the default
//! `out/jetfree/correct`. The ntuples are made here, with masses drawn from known shapes, so
//! that the fitted shapes can be checked (the real run's are in docs/STATISTICS.md).

mod common;

use common::{RepositoryCopy, hh4b_in, text, write_columns};
use hh4b_framework::arrow::array::{ArrayRef, BooleanArray, Float32Array};
use std::path::Path;
use std::sync::Arc;

/// A deterministic stream of uniform numbers in (0, 1) (splitmix64).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 + 0.5 / (1u64 << 53) as f64
    }

    /// A standard normal number (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next(), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// (jetfree, d, m1, m2) rows as pass 2's ntuple of one process.
fn write_ntuple(path: &Path, rows: &[(bool, f32, f32, f32)]) {
    let f32s = |f: fn(&(bool, f32, f32, f32)) -> f32| -> ArrayRef {
        Arc::new(Float32Array::from(rows.iter().map(f).collect::<Vec<_>>()))
    };
    let jetfree = BooleanArray::from(rows.iter().map(|r| r.0).collect::<Vec<_>>());
    write_columns(
        path,
        vec![
            ("jetfree", Arc::new(jetfree) as ArrayRef),
            ("d", f32s(|r| r.1)),
            ("m1", f32s(|r| r.2)),
            ("m2", f32s(|r| r.3)),
        ],
    );
}

/// The main job's ntuples: zz4b a round Gaussian peak at (90, 90) GeV of width 8 GeV (and
/// some events below the D threshold, elsewhere), QCD flat over [60, 180]² GeV², `qcd_events`
/// of them; the other processes empty.
fn write_main_job_ntuples(root: &Path, qcd_events: usize) {
    let dir = root.join("out/jetfree/correct/ntuple");
    let mut u = Uniform(5);
    let mut zz: Vec<(bool, f32, f32, f32)> = (0..400)
        .map(|_| {
            let (a, b) = (u.normal(), u.normal());
            (true, 0.95, (90.0 + 8.0 * a) as f32, (90.0 + 8.0 * b) as f32)
        })
        .collect();
    // Below the study's D > 0.9, or not jet-free: not fitted, although far off the peak.
    zz.extend([(true, 0.5, 150.0, 150.0), (false, 0.99, 160.0, 75.0)].repeat(50));
    write_ntuple(&dir.join("zz4b.parquet"), &zz);
    let qcd: Vec<(bool, f32, f32, f32)> = (0..qcd_events)
        .map(|_| {
            let (x, y) = (60.0 + 120.0 * u.next(), 60.0 + 120.0 * u.next());
            (true, 0.2, x as f32, y as f32)
        })
        .collect();
    write_ntuple(&dir.join("qcd.parquet"), &qcd);
    for empty in ["hh4b", "zh4b", "ttbar"] {
        write_ntuple(&dir.join(format!("{empty}.parquet")), &[]);
    }
}

/// The value of `parameter` in the printed table of fitted shapes.
fn fitted(out: &str, shape: &str, parameter: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.starts_with(shape) && l.contains(parameter))
        .unwrap_or_else(|| panic!("no fitted {shape} {parameter} in:\n{out}"));
    line.split_whitespace()
        .rev()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn the_study_fits_the_main_jobs_shapes_then_runs_its_toys() {
    let copy = RepositoryCopy::new();
    write_main_job_ntuples(&copy.root(), 2000);
    let o = hh4b_in(
        &copy.root(),
        &[
            "stats",
            "uncertainty",
            "--study",
            "configs/uncertainty_ntuple.toml",
            "--toys",
            "200",
            "--quiet",
        ],
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("shapes fitted to the events of out/jetfree/correct"),
        "{t}"
    );
    // 400 events of the peak (some under the masks' edges or outside the square): the peak
    // and both widths come back to a few of their errors (≈ 0.5 GeV for the mass).
    assert!((fitted(&t, "ZZ", "mass") - 90.0).abs() < 2.0, "{t}");
    for width in ["sigma_along", "sigma_across"] {
        assert!((fitted(&t, "ZZ", width) - 8.0).abs() < 1.5, "{width}: {t}");
    }
    // Flat QCD: no slope.
    assert!(fitted(&t, "QCD", "s_x = s_y").abs() < 0.01, "{t}");
    // The study's [yields] (the paper's), not the selected events' Σw, are the toys' means.
    assert!(
        t.contains("yields in the square from the study's [yields]: ZZ 64.000"),
        "{t}"
    );
    assert!(t.contains("200 toys fitted, 0 failed"), "{t}");
    assert!(
        t.contains("sig_unc = 0.") && t.contains("bkg_unc = 0."),
        "{t}"
    );
}

#[test]
fn too_few_events_name_the_selection_and_no_ntuple_names_the_job_to_run() {
    let copy = RepositoryCopy::new();
    let study = [
        "stats",
        "uncertainty",
        "--study",
        "configs/uncertainty_ntuple.toml",
    ];
    // No main job run yet: the missing ntuple is named.
    let o = hh4b_in(&copy.root(), &study);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("out/jetfree/correct/ntuple/hh4b.parquet"), "{t}");
    write_main_job_ntuples(&copy.root(), 4);
    let o = hh4b_in(&copy.root(), &study);
    let t = text(&o);
    assert!(!o.status.success() && !t.contains("panicked"), "{t}");
    assert!(
        t.contains("[ntuple] qcd (jetfree AND process = 'qcd')") && t.contains("too few"),
        "{t}"
    );
}
