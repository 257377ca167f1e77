//! `ColumnSummary`: weighted count, mean, RMS, min and max of numeric columns, as JSON.

use hh4b_framework::arrow::array::Array;
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::{Analyzer, BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Parameters of [`ColumnSummary`] (the framework adds `select_events`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ColumnSummaryParams {
    /// Numeric scalar columns or products to summarise.
    pub columns: Vec<String>,
    /// Column of per-event weights (unit weights when omitted).
    #[serde(default)]
    pub weight: Option<String>,
    /// Output JSON file, relative to the output directory (default `<label>.json`).
    #[serde(default)]
    pub file: Option<String>,
}

/// Summary of one column.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Moments {
    /// Events with a value.
    pub entries: u64,
    /// Sum of weights.
    pub sum_weights: f64,
    sum_wx: f64,
    sum_wx2: f64,
    /// Smallest value.
    pub min: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

impl Moments {
    fn add(&mut self, x: f64, w: f64) {
        self.entries += 1;
        self.sum_weights += w;
        self.sum_wx += w * x;
        self.sum_wx2 += w * x * x;
        self.min = Some(self.min.map_or(x, |m| m.min(x)));
        self.max = Some(self.max.map_or(x, |m| m.max(x)));
    }

    fn merge(&mut self, o: &Moments) {
        self.entries += o.entries;
        self.sum_weights += o.sum_weights;
        self.sum_wx += o.sum_wx;
        self.sum_wx2 += o.sum_wx2;
        self.min = match (self.min, o.min) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        self.max = match (self.max, o.max) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
    }

    /// Weighted mean.
    pub fn mean(&self) -> Option<f64> {
        (self.sum_weights != 0.0).then(|| self.sum_wx / self.sum_weights)
    }

    /// Weighted RMS about the mean.
    pub fn rms(&self) -> Option<f64> {
        self.mean()
            .map(|m| (self.sum_wx2 / self.sum_weights - m * m).max(0.0).sqrt())
    }
}

/// Summarises numeric columns over the selected events.
#[derive(Debug)]
pub struct ColumnSummary {
    columns: Vec<String>,
    weight: Option<String>,
    path: PathBuf,
}

impl Configurable for ColumnSummary {
    const TYPE: &'static str = "ColumnSummary";
    const SUMMARY: &'static str =
        "Weighted count, mean, RMS, min and max of numeric columns, written as JSON";
    type Params = ColumnSummaryParams;

    fn build(p: ColumnSummaryParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.columns.is_empty() {
            return Err(ModuleError::config("columns is empty"));
        }
        let file = p.file.unwrap_or_else(|| format!("{}.json", ctx.label));
        Ok(ColumnSummary {
            columns: p.columns,
            weight: p.weight,
            path: ctx.output_path(file),
        })
    }
}

impl Analyzer for ColumnSummary {
    type Acc = Vec<Moments>;

    fn consumes(&self) -> Vec<ColumnSpec> {
        self.columns
            .iter()
            .chain(&self.weight)
            .map(ColumnSpec::numeric)
            .collect()
    }

    fn new_accumulator(&self) -> Vec<Moments> {
        vec![Moments::default(); self.columns.len()]
    }

    fn fill(&self, acc: &mut Vec<Moments>, events: &EventBatch) -> Result<(), ModuleError> {
        let weights = self
            .weight
            .as_ref()
            .map(|w| events.numeric_as_f64(w))
            .transpose()?;
        for (m, name) in acc.iter_mut().zip(&self.columns) {
            let values = events.numeric_as_f64(name)?;
            for i in 0..values.len() {
                let w = match &weights {
                    Some(w) if w.is_null(i) => continue,
                    Some(w) => w.value(i),
                    None => 1.0,
                };
                if values.is_null(i) {
                    continue;
                }
                let x = values.value(i);
                if !x.is_finite() || !w.is_finite() {
                    return Err(ModuleError::event(
                        i,
                        format!("column '{name}' or its weight is not finite ({x}, {w})"),
                    ));
                }
                m.add(x, w);
            }
        }
        Ok(())
    }

    fn merge(&self, acc: &mut Vec<Moments>, other: Vec<Moments>) {
        for (a, o) in acc.iter_mut().zip(&other) {
            a.merge(o);
        }
    }

    fn finish(&self, acc: Vec<Moments>) -> Result<Vec<PathBuf>, ModuleError> {
        let summary: serde_json::Map<String, serde_json::Value> = self
            .columns
            .iter()
            .zip(&acc)
            .map(|(name, m)| {
                let value = serde_json::json!({
                    "entries": m.entries, "sum_weights": m.sum_weights,
                    "mean": m.mean(), "rms": m.rms(), "min": m.min, "max": m.max,
                });
                (name.clone(), value)
            })
            .collect();
        let text = serde_json::to_vec_pretty(&summary).map_err(ModuleError::batch)?;
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| ModuleError::batch(format!("{}: {e}", dir.display())))?;
        }
        let path = write_atomic(&self.path, &text)
            .map_err(|e| ModuleError::batch(format!("{}: {e}", self.path.display())))?;
        Ok(vec![path])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure};

    #[test]
    fn merges_batches_like_one() {
        let s: ColumnSummary = configure("columns = ['x']\nweight = 'w'").unwrap();
        let a = BatchBuilder::new(2)
            .f64("x", &[1.0, 3.0])
            .f64("w", &[1.0, 1.0])
            .build();
        let b = BatchBuilder::new(1)
            .f64("x", &[5.0])
            .f64("w", &[2.0])
            .build();
        let acc = analyze(&s, &[a, b]).unwrap();
        assert_eq!(acc[0].entries, 3);
        assert_eq!(acc[0].sum_weights, 4.0);
        assert_eq!(acc[0].mean(), Some(14.0 / 4.0));
        assert_eq!((acc[0].min, acc[0].max), (Some(1.0), Some(5.0)));
    }

    #[test]
    fn infinite_values_are_errors() {
        let s: ColumnSummary = configure("columns = ['x']").unwrap();
        let a = BatchBuilder::new(2).f64("x", &[1.0, f64::INFINITY]).build();
        assert_eq!(analyze(&s, &[a]).unwrap_err().row(), Some(1));
    }
}
