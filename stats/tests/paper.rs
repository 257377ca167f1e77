//! Acceptance: the paper's Table "Summary of the expected SM di-Higgs statistical significance
//! and 95% CL constraints on κλ" from its yields table (configs/paper_yields.toml).

use std::path::Path;

use hh4b_stats::{
    Correlation, CountingLikelihood, NuisanceTreatment, Response, ScanConfig, SignalModel,
    YieldTable, asimov_significance_rel, scan_kl,
};

/// The paper's rounding: results are quoted to about two significant figures.
const TOLERANCE: f64 = 0.05;

fn paper() -> YieldTable {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper_yields.toml");
    YieldTable::from_path(&path).expect("configs/paper_yields.toml parses")
}

/// (scheme, Z_A, 95% CL interval) as printed in the paper.
const PAPER: [(&str, f64, [f64; 2]); 4] = [
    ("stat-only", 3.3, [-0.59, 8.5]),
    ("optimistic", 3.1, [-0.81, 8.7]),
    ("realistic", 2.8, [-1.3, 9.3]),
    ("conservative", 2.1, [-2.1, 10.0]),
];

/// The single 95% CL interval for `scheme` under `treatment`.
fn interval(table: &YieldTable, scheme: &str, treatment: NuisanceTreatment) -> [f64; 2] {
    let model = SignalModel::from_table(table).unwrap();
    let scheme = table.scheme(scheme).unwrap();
    let l = CountingLikelihood::asimov_sm(model, table.background, scheme, treatment).unwrap();
    let scan = scan_kl(&l, &ScanConfig::default()).unwrap();
    assert_eq!(scan.intervals.len(), 1, "{:?}", scan.intervals);
    [scan.intervals[0].low, scan.intervals[0].high]
}

#[test]
fn significance_reproduces_the_paper() {
    let t = paper();
    // The paper's s is the SM ggF yield (20.5 at its working point); VBF adds 0.118.
    let s = t.ggf[0].events;
    for (name, want, _) in PAPER {
        let scheme = t.scheme(name).unwrap();
        let z = asimov_significance_rel(s, t.background, scheme.background).unwrap();
        assert!(
            (z - want).abs() < TOLERANCE,
            "{name}: Z_A = {z:.3}, paper {want}"
        );
    }
}

#[test]
fn default_treatment_reproduces_all_four_intervals() {
    let t = paper();
    for (name, _, want) in PAPER {
        let got = interval(&t, name, NuisanceTreatment::default());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < TOLERANCE, "{name}: {got:?}, paper {want:?}");
        }
    }
}

/// The other treatments, pinned at the values in docs/STATISTICS.md so the table stays true.
#[test]
fn documented_alternative_treatments() {
    let t = paper();
    let cases = [
        (
            Response::LogNormal,
            Correlation::Independent,
            [[-0.717, 8.656], [-1.031, 8.970], [-1.524, 9.463]],
        ),
        (
            Response::Gaussian,
            Correlation::Independent,
            [[-0.738, 8.677], [-1.241, 9.180], [-2.386, 10.325]],
        ),
        (
            Response::Gaussian,
            Correlation::Correlated,
            [[-0.850, 8.789], [-1.684, 9.623], [-3.653, 11.592]],
        ),
    ];
    for (response, correlation, intervals) in cases {
        let treatment = NuisanceTreatment {
            response,
            correlation,
        };
        for ((name, _, _), want) in PAPER[1..].iter().zip(intervals) {
            let got = interval(&t, name, treatment);
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g - w).abs() < 2e-3,
                    "{treatment:?} {name}: {got:?} vs {want:?}"
                );
            }
        }
    }
}
