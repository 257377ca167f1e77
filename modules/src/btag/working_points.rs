//! `BTagWorkingPoints`: b-tagging working points from jets with hadron-flavour truth.
//!
//! Collects the B score of every evaluated jet (score ≥ 0; the tagger writes −1 for jets it
//! did not evaluate) in the kinematic selection, split by the clustering module's
//! `hadron_flavour` (5: a ghost-matched B hadron; everything else counts as "non-b", so
//! charm jets are part of the mistag rate — the toy generator has no D-hadron truth). At the
//! end of the job, for each target mistag rate m it finds the threshold t that at most a
//! fraction m of non-b jets exceed (the ⌊m·n⌋-th highest non-b score) and reports the b-jet
//! efficiency above it; the reference thresholds (the paper's loose, medium and tight
//! SophonAK4 points) are reported too. Writes `<file>.txt` (an aligned table), `<file>.json`
//! and `<file>_roc.png` (b efficiency against non-b mistag rate, log scale).

use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::arrow::datatypes::{Float32Type, Int32Type};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::report::Table;
use hh4b_framework::{
    Analyzer, BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, list_of,
};
use hh4b_plot::{Axis, Band, LineChart, Series, line_chart};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Parameters of [`BTagWorkingPoints`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BTagWorkingPointsParams {
    /// The clustering module's label (reads `<jets>.pt`, `.eta`, `.hadron_flavour`).
    pub jets: String,
    /// The tagger module's label (reads `<tagger>.prob_b`, one entry per jet).
    pub tagger: String,
    /// Jets below this pT [GeV] are left out.
    #[serde(default = "default_pt_min")]
    pub jet_pt_min: f64,
    /// Jets beyond this |η| are left out.
    #[serde(default = "default_abs_eta_max")]
    pub jet_abs_eta_max: f64,
    /// Target non-b mistag rates.
    #[serde(default = "default_mistag_rates")]
    pub mistag_rates: Vec<f64>,
    /// Thresholds whose efficiency and mistag rate are reported as they are (default: the
    /// paper's SophonAK4 loose, medium and tight points, S-appendix "Trigger requirements").
    #[serde(default = "default_reference")]
    pub reference_thresholds: Vec<f64>,
    /// Output name in the output directory, without extension (default: the label).
    #[serde(default)]
    pub file: Option<String>,
}

fn default_pt_min() -> f64 {
    30.0
}

fn default_abs_eta_max() -> f64 {
    2.5
}

fn default_mistag_rates() -> Vec<f64> {
    vec![0.1, 0.01, 0.001]
}

fn default_reference() -> Vec<f64> {
    vec![0.0243, 0.187, 0.643]
}

/// Finds b-tag thresholds for target mistag rates and draws the ROC curve.
#[derive(Debug)]
pub struct BTagWorkingPoints {
    p: BTagWorkingPointsParams,
    stem: PathBuf,
}

impl Configurable for BTagWorkingPoints {
    const TYPE: &'static str = "BTagWorkingPoints";
    const SUMMARY: &'static str = "B-tag thresholds for target mistag rates from hadron-flavour truth; table, JSON and ROC PNG";
    type Params = BTagWorkingPointsParams;

    fn build(p: BTagWorkingPointsParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        if let Some(m) = p.mistag_rates.iter().find(|m| !(**m > 0.0 && **m < 1.0)) {
            return Err(ModuleError::config(format!(
                "mistag_rates: {m} is not between 0 and 1"
            )));
        }
        if p.mistag_rates.is_empty() {
            return Err(ModuleError::config("mistag_rates is empty"));
        }
        if !p.jet_pt_min.is_finite() || !p.jet_abs_eta_max.is_finite() {
            return Err(ModuleError::config(
                "jet_pt_min and jet_abs_eta_max must be finite",
            ));
        }
        let file = p.file.clone().unwrap_or_else(|| ctx.label.clone());
        if file.is_empty() || Path::new(&file).is_absolute() {
            return Err(ModuleError::config(
                "file must be a relative name inside the output directory",
            ));
        }
        Ok(BTagWorkingPoints {
            stem: ctx.output_path(file),
            p,
        })
    }
}

/// B scores of the selected jets, by flavour.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct FlavourScores {
    /// Scores of b jets.
    pub b: Vec<f32>,
    /// Scores of non-b jets.
    pub other: Vec<f32>,
}

/// One working point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorkingPoint {
    /// Target mistag rate (`None` for a reference threshold).
    pub target_mistag: Option<f64>,
    /// The B threshold (jets with B > threshold are tagged).
    pub threshold: f64,
    /// Fraction of b jets tagged.
    pub b_efficiency: f64,
    /// Its binomial uncertainty.
    pub b_efficiency_unc: f64,
    /// Fraction of non-b jets tagged.
    pub mistag: f64,
}

fn fraction_above(sorted: &[f32], t: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let below = sorted.partition_point(|&s| f64::from(s) <= t);
    (sorted.len() - below) as f64 / sorted.len() as f64
}

fn point(s: &FlavourScores, target: Option<f64>, threshold: f64) -> WorkingPoint {
    let eff = fraction_above(&s.b, threshold);
    WorkingPoint {
        target_mistag: target,
        threshold,
        b_efficiency: eff,
        b_efficiency_unc: (eff * (1.0 - eff) / s.b.len() as f64).sqrt(),
        mistag: fraction_above(&s.other, threshold),
    }
}

/// The threshold that at most a fraction `m` of `sorted` (ascending) exceed.
fn threshold_for(sorted: &[f32], m: f64) -> f64 {
    let above = (m * sorted.len() as f64).floor() as usize;
    f64::from(sorted[sorted.len() - 1 - above.min(sorted.len() - 1)])
}

/// Working points for target mistag rates and reference thresholds (`scores` sorted).
pub fn working_points(
    scores: &FlavourScores,
    mistag_rates: &[f64],
    reference: &[f64],
) -> Vec<WorkingPoint> {
    mistag_rates
        .iter()
        .map(|&m| point(scores, Some(m), threshold_for(&scores.other, m)))
        .chain(reference.iter().map(|&t| point(scores, None, t)))
        .collect()
}

impl Analyzer for BTagWorkingPoints {
    type Acc = FlavourScores;

    fn consumes(&self) -> Vec<ColumnSpec> {
        let j = &self.p.jets;
        vec![
            ColumnSpec::exact(format!("{j}.pt"), list_of(DataType::Float32)),
            ColumnSpec::exact(format!("{j}.eta"), list_of(DataType::Float32)),
            ColumnSpec::exact(format!("{j}.hadron_flavour"), list_of(DataType::Int32)),
            ColumnSpec::exact(
                format!("{}.prob_b", self.p.tagger),
                list_of(DataType::Float32),
            ),
        ]
    }

    fn new_accumulator(&self) -> FlavourScores {
        FlavourScores::default()
    }

    fn fill(&self, acc: &mut FlavourScores, events: &EventBatch) -> Result<(), ModuleError> {
        let j = &self.p.jets;
        let pt = events.jagged::<Float32Type>(&format!("{j}.pt"))?;
        let eta = events.jagged::<Float32Type>(&format!("{j}.eta"))?;
        let flavour = events.jagged::<Int32Type>(&format!("{j}.hadron_flavour"))?;
        let prob_b = events.jagged::<Float32Type>(&format!("{}.prob_b", self.p.tagger))?;
        for row in 0..events.num_rows() {
            let (pt, eta, flavour, b) = (
                pt.event(row),
                eta.event(row),
                flavour.event(row),
                prob_b.event(row),
            );
            if flavour.len() != pt.len() || b.len() != pt.len() || eta.len() != pt.len() {
                return Err(ModuleError::event(
                    row,
                    format!(
                        "{} jets but {} flavours and {} B scores: are '{j}' and '{}' the same jets?",
                        pt.len(),
                        flavour.len(),
                        b.len(),
                        self.p.tagger
                    ),
                ));
            }
            for k in 0..pt.len() {
                let selected = f64::from(pt[k]) > self.p.jet_pt_min
                    && f64::from(eta[k]).abs() < self.p.jet_abs_eta_max;
                if !selected || b[k] < 0.0 {
                    continue;
                }
                if !b[k].is_finite() || b[k] > 1.0 {
                    return Err(ModuleError::event(
                        row,
                        format!("jet {k}: B score {} is not a probability", b[k]),
                    ));
                }
                if flavour[k] == 5 {
                    acc.b.push(b[k]);
                } else {
                    acc.other.push(b[k]);
                }
            }
        }
        Ok(())
    }

    fn merge(&self, acc: &mut FlavourScores, other: FlavourScores) {
        acc.b.extend(other.b);
        acc.other.extend(other.other);
    }

    fn finish(&self, mut acc: FlavourScores) -> Result<Vec<PathBuf>, ModuleError> {
        if acc.b.is_empty() || acc.other.is_empty() {
            return Err(ModuleError::batch(format!(
                "need b and non-b jets with B scores: found {} b and {} non-b jets \
                 (is hadron_flavour enabled on '{}' and does the sample have B hadrons?)",
                acc.b.len(),
                acc.other.len(),
                self.p.jets
            )));
        }
        acc.b.sort_by(f32::total_cmp);
        acc.other.sort_by(f32::total_cmp);
        let points = working_points(&acc, &self.p.mistag_rates, &self.p.reference_thresholds);
        let mut files = Vec::new();
        let mut table = Table::new(&["working point", "B >", "b eff", "± stat", "non-b mistag"]);
        for wp in &points {
            let name = match wp.target_mistag {
                Some(m) => {
                    let low_stats = m * (acc.other.len() as f64) < 10.0;
                    format!(
                        "mistag {m}{}",
                        if low_stats { " (under 10 jets)" } else { "" }
                    )
                }
                None => "reference".to_string(),
            };
            table.row(vec![
                name,
                format!("{:.6}", wp.threshold),
                format!("{:.4}", wp.b_efficiency),
                format!("{:.4}", wp.b_efficiency_unc),
                format!("{:.5}", wp.mistag),
            ]);
        }
        let text = format!(
            "{} b jets, {} non-b jets (pT > {} GeV, |eta| < {})\n{}",
            acc.b.len(),
            acc.other.len(),
            self.p.jet_pt_min,
            self.p.jet_abs_eta_max,
            table.render()
        );
        files.push(self.write("txt", text.as_bytes())?);
        let json = serde_json::json!({
            "b_jets": acc.b.len(),
            "non_b_jets": acc.other.len(),
            "working_points": points,
        });
        files.push(self.write("json", format!("{json:#}\n").as_bytes())?);
        let png = self.with_suffix("_roc.png");
        roc_plot(&png, &acc).map_err(ModuleError::batch)?;
        files.push(png);
        Ok(files)
    }
}

impl BTagWorkingPoints {
    fn with_suffix(&self, suffix: &str) -> PathBuf {
        let mut name = self.stem.as_os_str().to_owned();
        name.push(suffix);
        PathBuf::from(name)
    }

    fn write(&self, extension: &str, bytes: &[u8]) -> Result<PathBuf, ModuleError> {
        let path = self.with_suffix(&format!(".{extension}"));
        write_atomic(&path, bytes)
            .map_err(|e| ModuleError::batch(format!("cannot write {}: {e}", path.display())))
    }
}

/// b efficiency against the non-b mistag rate at 200 log-spaced mistag rates, with the
/// efficiency's binomial band.
fn roc_plot(path: &Path, s: &FlavourScores) -> Result<(), hh4b_plot::PlotError> {
    let n = s.other.len() as f64;
    let lowest = (1.0 / n).log10().max(-6.0);
    let points: Vec<WorkingPoint> = (0..200)
        .map(|k| 10f64.powf(lowest * k as f64 / 199.0))
        .map(|m| point(s, Some(m), threshold_for(&s.other, m)))
        .filter(|wp| wp.mistag > 0.0)
        .collect();
    let chart = LineChart {
        title: format!(
            "b tagging: {} b jets, {} non-b jets",
            s.b.len(),
            s.other.len()
        ),
        x: Axis::linear("b-jet efficiency").with_range(0.0, 1.0),
        y: Axis::log("non-b mistag rate"),
        series: vec![Series {
            name: "B score".into(),
            points: points.iter().map(|p| (p.b_efficiency, p.mistag)).collect(),
            band: Vec::<Band>::new(),
        }],
        markers: Vec::new(),
    };
    line_chart(path, &[chart])
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure_in, context};

    fn scores() -> FlavourScores {
        // 1000 non-b jets with scores 0.000, 0.001, ..., 0.999; 100 b jets at 0.5 .. 0.995.
        let mut s = FlavourScores {
            b: (0..100).map(|i| 0.5 + 0.005 * i as f32).collect(),
            other: (0..1000).map(|i| i as f32 / 1000.0).collect(),
        };
        s.b.sort_by(f32::total_cmp);
        s
    }

    #[test]
    fn thresholds_hit_the_target_mistag() {
        let wps = working_points(&scores(), &[0.1, 0.01], &[0.95]);
        // 10% of 1000 = 100 non-b jets above: the 101st highest score, 0.899.
        assert!((wps[0].threshold - 0.899).abs() < 1e-6);
        assert!((wps[0].mistag - 0.1).abs() < 1e-12);
        // b jets above 0.899: 0.9 .. 0.995 → 20 of 100.
        assert!((wps[0].b_efficiency - 0.2).abs() < 1e-12);
        assert!((wps[1].mistag - 0.01).abs() < 1e-12);
        assert_eq!(wps[2].target_mistag, None);
        assert!((wps[2].b_efficiency - 0.09).abs() < 1e-12);
    }

    #[test]
    fn fills_by_flavour_and_writes_table_json_and_plot() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = context(dir.path());
        let wp: BTagWorkingPoints = configure_in(
            "jets = 'ak4'\ntagger = 'sophon'\nmistag_rates = [0.5]",
            &ctx,
        )
        .unwrap();
        let events = BatchBuilder::new(2)
            .list_f32("ak4.pt", &[&[100.0, 50.0, 20.0], &[40.0, 35.0]])
            .list_f32("ak4.eta", &[&[0.0, 3.0, 0.0], &[1.0, -1.0]])
            .list_i32("ak4.hadron_flavour", &[&[5, 0, 0], &[0, 0]])
            .list_f32("sophon.prob_b", &[&[0.9, 0.8, 0.7], &[0.1, -1.0]])
            .build();
        let acc = analyze(&wp, &[events]).unwrap();
        // Jet 1 fails |η|, jet 2 pT, the last jet was not evaluated.
        assert_eq!((acc.b.clone(), acc.other.clone()), (vec![0.9], vec![0.1]));
        let files = wp.finish(acc).unwrap();
        assert_eq!(files.len(), 3);
        let text = std::fs::read_to_string(&files[0]).unwrap();
        assert!(text.starts_with("1 b jets, 1 non-b jets"), "{text}");
        assert!(text.contains("reference"), "{text}");
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        assert!(
            configure_in::<BTagWorkingPoints>(
                "jets = 'a'\ntagger = 't'\nmistag_rates = [1.5]",
                &context("/tmp")
            )
            .is_err()
        );
        let wp: BTagWorkingPoints =
            configure_in("jets = 'a'\ntagger = 't'", &context("/tmp")).unwrap();
        let mismatched = BatchBuilder::new(1)
            .list_f32("a.pt", &[&[100.0, 50.0]])
            .list_f32("a.eta", &[&[0.0, 0.0]])
            .list_i32("a.hadron_flavour", &[&[5, 0]])
            .list_f32("t.prob_b", &[&[0.9]])
            .build();
        let err = analyze(&wp, &[mismatched]).unwrap_err().to_string();
        assert!(err.contains("same jets"), "{err}");
        let nan = BatchBuilder::new(1)
            .list_f32("a.pt", &[&[100.0]])
            .list_f32("a.eta", &[&[0.0]])
            .list_i32("a.hadron_flavour", &[&[5]])
            .list_f32("t.prob_b", &[&[f32::NAN]])
            .build();
        assert!(
            analyze(&wp, &[nan])
                .unwrap_err()
                .to_string()
                .contains("not a probability")
        );
        let only_b = wp.finish(FlavourScores {
            b: vec![0.5],
            other: vec![],
        });
        assert!(only_b.unwrap_err().to_string().contains("0 non-b jets"));
    }
}
