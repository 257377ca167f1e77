//! `MassPlane`: the 2D (m̂1, m̂2) histogram, each event filled half at (m̂1, m̂2) and half at
//! (m̂2, m̂1) as the paper does, so the plane is symmetric; JSON and a heatmap per process.

use super::axis::{Axis, BinningParams};
use super::columns::finite_values;
use super::hist::ProcessHists;
use super::sink::{Sink, SinkParams};
use hh4b_framework::{Analyzer, BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Parameters of [`MassPlane`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct MassPlaneParams {
    /// Estimated m̂1 (GeV).
    pub m1: String,
    /// Estimated m̂2 (GeV).
    pub m2: String,
    /// Binning of both axes (default: 32 bins over 40–200 GeV).
    #[serde(flatten)]
    pub binning: BinningParams,
    /// Title of the first axis (with units).
    #[serde(default = "default_x_title")]
    pub x_title: String,
    /// Title of the second axis (with units).
    #[serde(default = "default_y_title")]
    pub y_title: String,
    /// Weights, process split and file name.
    #[serde(flatten)]
    pub sink: SinkParams,
}

fn default_x_title() -> String {
    "m(h1) estimate [GeV]".into()
}

fn default_y_title() -> String {
    "m(h2) estimate [GeV]".into()
}

/// Symmetrised 2D mass-plane histogram per process.
#[derive(Debug)]
pub struct MassPlane {
    m1: String,
    m2: String,
    x: Axis,
    y: Axis,
    sink: Sink,
}

impl Configurable for MassPlane {
    const TYPE: &'static str = "MassPlane";
    const SUMMARY: &'static str =
        "2D (m1, m2) histogram filled symmetrically, per process; JSON and PNG heatmaps";
    type Params = MassPlaneParams;

    fn build(p: MassPlaneParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let axis = |title: &str| {
            p.binning
                .axis(title, Some((32, 40.0, 200.0)))
                .map_err(ModuleError::config)
        };
        Ok(MassPlane {
            x: axis(&p.x_title)?,
            y: axis(&p.y_title)?,
            m1: p.m1,
            m2: p.m2,
            sink: Sink::new(p.sink, ctx)?,
        })
    }
}

impl Analyzer for MassPlane {
    type Acc = ProcessHists;

    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut specs = vec![ColumnSpec::numeric(&self.m1), ColumnSpec::numeric(&self.m2)];
        specs.extend(self.sink.consumes());
        specs
    }

    fn new_accumulator(&self) -> ProcessHists {
        ProcessHists::new(self.x.bins() * self.y.bins())
    }

    fn fill(&self, acc: &mut ProcessHists, events: &EventBatch) -> Result<(), ModuleError> {
        let (m1, m2) = (
            finite_values(events, &self.m1)?,
            finite_values(events, &self.m2)?,
        );
        let (w, process) = self.sink.rows(events)?;
        let n = self.y.bins();
        for row in 0..events.num_rows() {
            let (Some(a), Some(b), Some(w)) = (m1[row], m2[row], w[row]) else {
                continue;
            };
            let hist = acc.get(&process[row]);
            hist.entries += 1;
            let cells =
                [(a, b), (b, a)].map(|(x, y)| Some(self.x.index(x)? * n + self.y.index(y)?));
            match cells {
                // On the diagonal both halves land in one cell: one event, weight w.
                [Some(c), Some(d)] if c == d => hist.add(c, w, w * w),
                halves => {
                    for half in halves {
                        match half {
                            Some(c) => hist.add(c, 0.5 * w, 0.25 * w * w),
                            None => hist.outside += 0.5 * w,
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn merge(&self, acc: &mut ProcessHists, other: ProcessHists) {
        acc.merge(other);
    }

    fn finish(&self, acc: ProcessHists) -> Result<Vec<PathBuf>, ModuleError> {
        let mut files = vec![self.sink.write_json(&acc, &[&self.x, &self.y])?];
        files.extend(self.sink.write_heatmaps(
            &acc,
            &self.x,
            &self.y,
            "Mass plane",
            "Events per bin",
        )?);
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, analyze, configure, configure_in, context};

    #[test]
    fn fills_half_and_half_symmetrically_by_process() {
        let plane: MassPlane = configure(
            "m1 = 'a'\nm2 = 'b'\nbins = 4\nrange = [0.0, 4.0]\nweight = 'w'\nprocess = 'p'",
        )
        .unwrap();
        let first = BatchBuilder::new(2)
            .f32("a", &[0.5, 2.5])
            .f32("b", &[1.5, 2.5])
            .f64("w", &[2.0, 1.0])
            .utf8("p", &["qcd", "hh4b"])
            .build();
        let second = BatchBuilder::new(1)
            .f32("a", &[0.5])
            .f32("b", &[9.0])
            .f64("w", &[1.0])
            .utf8("p", &["qcd"])
            .build();
        let acc = analyze(&plane, &[first, second]).unwrap();
        let qcd = &acc.by_process["qcd"];
        assert_eq!((qcd.values[1], qcd.values[4]), (1.0, 1.0));
        assert_eq!(qcd.variances[1], 1.0);
        assert_eq!((qcd.entries, qcd.outside), (2, 1.0));
        let hh = &acc.by_process["hh4b"];
        assert_eq!((hh.values[10], hh.variances[10]), (1.0, 1.0));
    }

    #[test]
    fn writes_json_and_one_heatmap_per_process() {
        let dir = std::env::temp_dir().join(format!("hh4b-plane-{}", std::process::id()));
        let plane: MassPlane = configure_in(
            "m1 = 'a'\nm2 = 'b'\nprocess = 'p'\nfile = 'plane'",
            &context(&dir),
        )
        .unwrap();
        let events = BatchBuilder::new(3)
            .f32("a", &[100.0, 120.0, 60.0])
            .f32("b", &[150.0, 125.0, 180.0])
            .utf8("p", &["qcd", "hh4b", "qcd"])
            .build();
        let files = plane.finish(analyze(&plane, &[events]).unwrap()).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["plane.json", "plane_hh4b.png", "plane_qcd.png"]);
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&files[0]).unwrap()).unwrap();
        assert_eq!(json["processes"]["qcd"]["entries"], 2);
        assert_eq!(json["axes"][0]["edges"].as_array().unwrap().len(), 33);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_binning_is_refused() {
        let err = configure::<MassPlane>("m1 = 'a'\nm2 = 'b'\nedges = [1.0, 0.0]").unwrap_err();
        assert!(err[0].contains("strictly increasing"), "{err:?}");
    }
}
