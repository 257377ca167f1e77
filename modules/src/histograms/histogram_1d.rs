//! `Histogram1D`: a weighted 1D histogram of any numeric column, per process; JSON and a
//! stacked PNG with a legend.

use super::axis::{Axis, BinningParams};
use super::columns::finite_values;
use super::hist::ProcessHists;
use super::sink::{Sink, SinkParams};
use hh4b_framework::{Analyzer, BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Parameters of [`Histogram1D`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct Histogram1DParams {
    /// Numeric column or product to histogram (any integer or float type).
    pub column: String,
    /// Axis title with units (default: the column name).
    #[serde(default)]
    pub title: Option<String>,
    /// Binning (`bins` and `range`, or `edges`; required).
    #[serde(flatten)]
    pub binning: BinningParams,
    /// Weights, process split and file name.
    #[serde(flatten)]
    pub sink: SinkParams,
}

/// Weighted 1D histogram per process; values outside the edges are counted in `outside`.
#[derive(Debug)]
pub struct Histogram1D {
    column: String,
    axis: Axis,
    sink: Sink,
}

impl Configurable for Histogram1D {
    const TYPE: &'static str = "Histogram1D";
    const SUMMARY: &'static str =
        "Weighted 1D histogram of a numeric column per process; JSON and a stacked PNG";
    type Params = Histogram1DParams;

    fn build(p: Histogram1DParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let title = p.title.as_deref().unwrap_or(&p.column);
        let axis = p.binning.axis(title, None).map_err(ModuleError::config)?;
        Ok(Histogram1D {
            axis,
            column: p.column,
            sink: Sink::new(p.sink, ctx)?,
        })
    }
}

impl Analyzer for Histogram1D {
    type Acc = ProcessHists;

    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut specs = vec![ColumnSpec::numeric(&self.column)];
        specs.extend(self.sink.consumes());
        specs
    }

    fn new_accumulator(&self) -> ProcessHists {
        ProcessHists::new(self.axis.bins())
    }

    fn fill(&self, acc: &mut ProcessHists, events: &EventBatch) -> Result<(), ModuleError> {
        let values = finite_values(events, &self.column)?;
        let (w, process) = self.sink.rows(events)?;
        for row in 0..events.num_rows() {
            let (Some(x), Some(w)) = (values[row], w[row]) else {
                continue;
            };
            let hist = acc.get(&process[row]);
            hist.entries += 1;
            match self.axis.index(x) {
                Some(bin) => hist.add(bin, w, w * w),
                None => hist.outside += w,
            }
        }
        Ok(())
    }

    fn merge(&self, acc: &mut ProcessHists, other: ProcessHists) {
        acc.merge(other);
    }

    fn finish(&self, acc: ProcessHists) -> Result<Vec<PathBuf>, ModuleError> {
        let json = self.sink.write_json(&acc, &[&self.axis])?;
        let png = self
            .sink
            .write_stack(&acc, &self.axis, &self.column, "Events per bin")?;
        Ok(vec![json, png])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure, configure_in, context};

    #[test]
    fn fills_by_process_and_counts_outside() {
        let h: Histogram1D =
            configure("column = 'x'\nedges = [0.0, 1.0, 3.0]\nprocess = 'p'\nweight = 'w'")
                .unwrap();
        let events = BatchBuilder::new(4)
            .i64("x", &[0, 2, 5, 1])
            .f32("w", &[1.0, 2.0, 3.0, 0.5])
            .i32("p", &[1, 1, 1, 2])
            .build();
        let acc = analyze(&h, &[events.clone(), events]).unwrap();
        let one = &acc.by_process["1"];
        assert_eq!(one.values, [2.0, 4.0]);
        assert_eq!(one.variances, [2.0, 8.0]);
        assert_eq!((one.entries, one.outside), (6, 6.0));
        assert_eq!(acc.by_process["2"].values, [0.0, 1.0]);
    }

    #[test]
    fn writes_json_and_a_stacked_plot() {
        let dir = std::env::temp_dir().join(format!("hh4b-h1d-{}", std::process::id()));
        let h: Histogram1D = configure_in(
            "column = 'ht'\ntitle = 'HT [GeV]'\nbins = 10\nrange = [0.0, 1000.0]\nprocess = 'p'",
            &context(&dir),
        )
        .unwrap();
        let events = BatchBuilder::new(4)
            .f64("ht", &[150.0, 420.0, 460.0, 800.0])
            .utf8("p", &["qcd", "qcd", "hh4b", "ttbar"])
            .build();
        let files = h.finish(analyze(&h, &[events]).unwrap()).unwrap();
        assert_eq!(files, [dir.join("test.json"), dir.join("test.png")]);
        assert!(std::fs::metadata(&files[1]).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn binning_is_required_and_nan_is_an_error() {
        assert!(
            configure::<Histogram1D>("column = 'x'").unwrap_err()[0].contains("bins and range")
        );
        let h: Histogram1D = configure("column = 'x'\nbins = 2\nrange = [0.0, 1.0]").unwrap();
        let events = BatchBuilder::new(1).f64("x", &[f64::NAN]).build();
        assert_eq!(analyze(&h, &[events]).unwrap_err().row(), Some(0));
    }
}
