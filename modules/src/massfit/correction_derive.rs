//! `DiagonalCorrectionDerive`: the `derive` pass of the diagonal correction (paper, "Mass
//! window definition"). Accumulates, per (D, M) bin, the Δ = |m̂2 − m̂1| distribution of the
//! estimates and the summed per-event p(m1, m2), and writes the correction as JSON.

use super::scores::score_rows;
use crate::histograms::columns::{finite_values, weights};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::{
    Analyzer, BuildContext, ColumnSpec, ColumnType, Configurable, EventBatch, ModuleError,
};
use hh4b_massfit::{CorrectionBinning, CorrectionBuilder, Grid};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Parameters of [`DiagonalCorrectionDerive`] (the framework adds `select_events`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagonalCorrectionDeriveParams {
    /// Event-tagger score D of each event (e.g. `ens.d`).
    pub d: String,
    /// Estimated m̂1 (GeV).
    pub m1: String,
    /// Estimated m̂2 (GeV).
    pub m2: String,
    /// Scores column whose p(m1, m2) grids, summed, make the target Δ distribution
    /// (`FixedSizeList<Float32, 136|138>` or `List<Float32>`).
    pub scores: String,
    /// Column of per-event weights (unit weights when omitted).
    #[serde(default)]
    pub weight: Option<String>,
    /// Output JSON file, relative to the output directory (default `<label>.json`).
    #[serde(default)]
    pub file: Option<String>,
    /// Bin edges in D.
    #[serde(default = "default_d_edges")]
    pub d_edges: Vec<f64>,
    /// Bin edges in the mean mass M = (m̂1 + m̂2)/2, GeV.
    #[serde(default = "default_m_edges")]
    pub m_edges: Vec<f64>,
    /// Bin edges in Δ = |m̂2 − m̂1|, GeV; fine bins resolve the diagonal pile-up.
    #[serde(default = "default_delta_edges")]
    pub delta_edges: Vec<f64>,
}

fn default_d_edges() -> Vec<f64> {
    CorrectionBinning::default().d_edges
}

fn default_m_edges() -> Vec<f64> {
    CorrectionBinning::default().m_edges
}

fn default_delta_edges() -> Vec<f64> {
    CorrectionBinning::default().delta_edges
}

/// Derives the diagonal correction from the selected events and writes it as JSON (the file
/// [`super::DiagonalCorrection`] reads). Events with a null input or weight are skipped;
/// non-finite values and unusable scores are event errors.
#[derive(Debug)]
pub struct DiagonalCorrectionDerive {
    p: DiagonalCorrectionDeriveParams,
    empty: CorrectionBuilder,
    path: PathBuf,
}

impl Configurable for DiagonalCorrectionDerive {
    const TYPE: &'static str = "DiagonalCorrectionDerive";
    const SUMMARY: &'static str = "Derives the diagonal (m1, m2) correction from D, the estimates and the summed p(m1, m2); writes JSON";
    type Params = DiagonalCorrectionDeriveParams;

    fn build(p: DiagonalCorrectionDeriveParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let binning = CorrectionBinning {
            d_edges: p.d_edges.clone(),
            m_edges: p.m_edges.clone(),
            delta_edges: p.delta_edges.clone(),
        };
        let empty = CorrectionBuilder::new(binning).map_err(ModuleError::config)?;
        let file = p
            .file
            .clone()
            .unwrap_or_else(|| format!("{}.json", ctx.label));
        Ok(DiagonalCorrectionDerive {
            path: ctx.output_path(file),
            empty,
            p,
        })
    }
}

impl Analyzer for DiagonalCorrectionDerive {
    type Acc = CorrectionBuilder;

    fn consumes(&self) -> Vec<ColumnSpec> {
        let p = &self.p;
        let mut specs: Vec<ColumnSpec> = [&p.d, &p.m1, &p.m2]
            .into_iter()
            .chain(&p.weight)
            .map(ColumnSpec::numeric)
            .collect();
        specs.push(ColumnSpec {
            name: p.scores.clone(),
            ty: ColumnType::Any,
        });
        specs
    }

    fn new_accumulator(&self) -> CorrectionBuilder {
        self.empty.clone()
    }

    fn fill(&self, acc: &mut CorrectionBuilder, events: &EventBatch) -> Result<(), ModuleError> {
        let p = &self.p;
        let (d, m1, m2) = (
            finite_values(events, &p.d)?,
            finite_values(events, &p.m1)?,
            finite_values(events, &p.m2)?,
        );
        let w = weights(events, p.weight.as_deref())?;
        let scores = score_rows(events, &p.scores)?;
        for row in 0..events.num_rows() {
            let (Some(d), Some(m1), Some(m2), Some(w), Some(s)) =
                (d[row], m1[row], m2[row], w[row], scores[row])
            else {
                continue;
            };
            let grid = Grid::from_scores(s)
                .map_err(|e| ModuleError::event(row, format!("column '{}': {e}", p.scores)))?;
            acc.fill(d, m1, m2, &grid, w)
                .map_err(|e| ModuleError::event(row, e))?;
        }
        Ok(())
    }

    fn merge(&self, acc: &mut CorrectionBuilder, other: CorrectionBuilder) {
        // Every accumulator is a clone of `empty`, so the binnings always match and the
        // merge cannot fail.
        let _ = acc.merge(&other);
    }

    fn finish(&self, acc: CorrectionBuilder) -> Result<Vec<PathBuf>, ModuleError> {
        let fail =
            |e: &dyn std::fmt::Display| ModuleError::batch(format!("{}: {e}", self.path.display()));
        let json = acc.build().to_json().map_err(|e| fail(&e))?;
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| fail(&e))?;
        }
        let path = write_atomic(&self.path, json.as_bytes()).map_err(|e| fail(&e))?;
        Ok(vec![path])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure_in, context};
    use hh4b_massfit::Correction;

    #[test]
    fn writes_a_correction_that_reads_back_with_its_binning() {
        let dir = hh4b_framework::harness::scratch_dir("derive");
        let derive: DiagonalCorrectionDerive = configure_in(
            "d = 'd'\nm1 = 'm1'\nm2 = 'm2'\nscores = 's'\nd_edges = [0.0, 1.0]\nfile = 'sub/corr.json'",
            &context(&dir),
        )
        .unwrap();
        let flat = vec![1.0f32; 136];
        let batch = |m: f32| {
            BatchBuilder::new(2)
                .f32("d", &[0.5, 0.7])
                .f32("m1", &[m, m + 5.0])
                .f32("m2", &[m, m + 30.0])
                .list_f32("s", &[&flat, &flat])
                .build()
        };
        let acc = analyze(&derive, &[batch(100.0), batch(120.0)]).unwrap();
        let files = derive.finish(acc).unwrap();
        assert_eq!(files, [dir.join("sub/corr.json")]);
        let corr = Correction::from_json(&std::fs::read_to_string(&files[0]).unwrap()).unwrap();
        assert_eq!(corr.binning().d_edges, [0.0, 1.0]);
        // An estimate on the diagonal is pushed off it, with M kept.
        let (a, b) = corr.apply(0.5, 100.0, 100.0);
        assert!(
            b - a > 0.0 && ((a + b) / 2.0 - 100.0).abs() < 1e-9,
            "{a} {b}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_edges_and_bad_scores_are_errors() {
        let err = configure_in::<DiagonalCorrectionDerive>(
            "d = 'd'\nm1 = 'a'\nm2 = 'b'\nscores = 's'\nm_edges = [100.0, 50.0]",
            &context(std::env::temp_dir()),
        )
        .unwrap_err();
        assert!(err[0].contains("M bin edges"), "{err:?}");
        let derive: DiagonalCorrectionDerive = configure_in(
            "d = 'd'\nm1 = 'a'\nm2 = 'b'\nscores = 's'",
            &context(std::env::temp_dir()),
        )
        .unwrap();
        let events = BatchBuilder::new(1)
            .f32("d", &[0.5])
            .f32("a", &[100.0])
            .f32("b", &[110.0])
            .list_f32("s", &[&[f32::NAN; 136]])
            .build();
        let err = analyze(&derive, &[events]).unwrap_err();
        assert_eq!(err.row(), Some(0));
        assert!(err.to_string().contains("column 's'"), "{err}");
    }
}
