//! `SummedProbability`: Σ_events w · p(m1, m2), the events' classifier grids summed per
//! process (the target of the diagonal correction, and the paper's "summed p" plots).

use super::axis::Axis;
use super::hist::ProcessHists;
use super::sink::{Sink, SinkParams};
use crate::massfit::scores::score_rows;
use hh4b_framework::{
    Analyzer, BuildContext, ColumnSpec, ColumnType, Configurable, EventBatch, ModuleError,
};
use hh4b_massfit::{CELL_WIDTH, GRID_SIZE, Grid, MASS_MIN};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Parameters of [`SummedProbability`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct SummedProbabilityParams {
    /// Scores column (`FixedSizeList<Float32, 136|138>` or `List<Float32>`).
    pub scores: String,
    /// Weights, process split and file name.
    #[serde(flatten)]
    pub sink: SinkParams,
}

/// Sums the events' unit-sum 16 × 16 grids over 40–200 GeV, weighted, per process.
/// Unusable scores (NaN, negative, all zero, wrong length) are event errors.
#[derive(Debug)]
pub struct SummedProbability {
    scores: String,
    axis: Axis,
    sink: Sink,
}

impl Configurable for SummedProbability {
    const TYPE: &'static str = "SummedProbability";
    const SUMMARY: &'static str = "Sum of the events' p(m1, m2) grids from a scores column, per process; JSON and PNG heatmaps";
    type Params = SummedProbabilityParams;

    fn build(p: SummedProbabilityParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let hi = MASS_MIN + CELL_WIDTH * GRID_SIZE as f64;
        let axis =
            Axis::uniform("m(h) [GeV]", GRID_SIZE, MASS_MIN, hi).map_err(ModuleError::config)?;
        Ok(SummedProbability {
            scores: p.scores,
            axis,
            sink: Sink::new(p.sink, ctx)?,
        })
    }
}

impl Analyzer for SummedProbability {
    type Acc = ProcessHists;

    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut specs = vec![ColumnSpec {
            name: self.scores.clone(),
            ty: ColumnType::Any,
        }];
        specs.extend(self.sink.consumes());
        specs
    }

    fn new_accumulator(&self) -> ProcessHists {
        ProcessHists::new(GRID_SIZE * GRID_SIZE)
    }

    fn fill(&self, acc: &mut ProcessHists, events: &EventBatch) -> Result<(), ModuleError> {
        let scores = score_rows(events, &self.scores)?;
        let (w, process) = self.sink.rows(events)?;
        for row in 0..events.num_rows() {
            let (Some(s), Some(w)) = (scores[row], w[row]) else {
                continue;
            };
            let grid = Grid::from_scores(s)
                .map_err(|e| ModuleError::event(row, format!("column '{}': {e}", self.scores)))?;
            let hist = acc.get(&process[row]);
            hist.entries += 1;
            for (cell, &p) in grid.cells().iter().enumerate() {
                hist.add(cell, w * p, (w * p).powi(2));
            }
        }
        Ok(())
    }

    fn merge(&self, acc: &mut ProcessHists, other: ProcessHists) {
        acc.merge(other);
    }

    fn finish(&self, acc: ProcessHists) -> Result<Vec<PathBuf>, ModuleError> {
        let x = Axis {
            title: "m(h1) [GeV]".into(),
            ..self.axis.clone()
        };
        let y = Axis {
            title: "m(h2) [GeV]".into(),
            ..self.axis.clone()
        };
        let mut files = vec![self.sink.write_json(&acc, &[&x, &y])?];
        files.extend(self.sink.write_heatmaps(
            &acc,
            &x,
            &y,
            "Summed p(m1, m2)",
            "Σ w·p per cell",
        )?);
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure};

    #[test]
    fn sums_unit_grids_with_weights_and_refuses_bad_scores() {
        let sp: SummedProbability = configure("scores = 's'\nweight = 'w'").unwrap();
        let mut one_hot = vec![0.0f32; 138];
        one_hot[1] = 0.7; // cell (0, 1): half to (0, 1), half to (1, 0)
        one_hot[136] = 0.3; // QCD: not part of the grid
        let flat = vec![1.0f32; 136];
        let events = BatchBuilder::new(2)
            .list_f32("s", &[&one_hot, &flat])
            .f64("w", &[2.0, 1.0])
            .build();
        let acc = analyze(&sp, &[events]).unwrap();
        let all = &acc.by_process["all"];
        assert!((all.sum() - 3.0).abs() < 1e-9);
        // A flat set of classes: off-diagonal cells get half a class each, of 136 classes.
        let flat_cell = 0.5 / 136.0;
        assert!(
            (all.values[1] - (1.0 + flat_cell)).abs() < 1e-9,
            "{}",
            all.values[1]
        );
        assert!((all.values[GRID_SIZE] - all.values[1]).abs() < 1e-12);
        let bad = BatchBuilder::new(1)
            .list_f32("s", &[&[0.0; 136]])
            .f64("w", &[1.0])
            .build();
        assert_eq!(analyze(&sp, &[bad]).unwrap_err().row(), Some(0));
    }
}
