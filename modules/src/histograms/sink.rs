//! What every histogram sink shares: weight and process columns, output names, and writing
//! the JSON and the plots.

use super::axis::Axis;
use super::columns::{process_labels, process_spec, weights};
use super::hist::ProcessHists;
use crate::plot::{self, Heatmap, Stack};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::{BuildContext, ColumnSpec, EventBatch, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Parameters every histogram sink has (the framework adds `select_events`).
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
pub struct SinkParams {
    /// Column of per-event weights (unit weights when omitted; events with a null weight
    /// are skipped).
    #[serde(default)]
    pub weight: Option<String>,
    /// Column splitting the histograms by process: strings or integers (one histogram,
    /// "all", when omitted).
    #[serde(default)]
    pub process: Option<String>,
    /// Output name, relative to the output directory, without extension: `<file>.json` and
    /// `<file>.png` or `<file>_<process>.png` (default: the module label).
    #[serde(default)]
    pub file: Option<String>,
}

/// The shared part of a built sink.
#[derive(Debug)]
pub struct Sink {
    weight: Option<String>,
    process: Option<String>,
    stem: PathBuf,
}

/// A process label as it may appear in a file name.
fn file_part(process: &str) -> String {
    process
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl Sink {
    /// Checks the parameters; output names are resolved in the output directory.
    pub fn new(p: SinkParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        let file = p.file.unwrap_or_else(|| ctx.label.clone());
        if file.is_empty() || Path::new(&file).is_absolute() {
            return Err(ModuleError::config(
                "file must be a relative name inside the output directory",
            ));
        }
        Ok(Sink {
            weight: p.weight,
            process: p.process,
            stem: ctx.output_path(file),
        })
    }

    /// The weight and process columns it reads.
    pub fn consumes(&self) -> Vec<ColumnSpec> {
        let mut specs: Vec<ColumnSpec> = self.weight.iter().map(ColumnSpec::numeric).collect();
        specs.extend(self.process.as_deref().map(process_spec));
        specs
    }

    /// Per event: the weight (`None` to skip the event) and the process label.
    pub fn rows<'a>(
        &self,
        events: &'a EventBatch,
    ) -> Result<(Vec<Option<f64>>, Vec<Cow<'a, str>>), ModuleError> {
        Ok((
            weights(events, self.weight.as_deref())?,
            process_labels(events, self.process.as_deref())?,
        ))
    }

    fn path(&self, suffix: &str, ext: &str) -> PathBuf {
        let name = self
            .stem
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        self.stem.with_file_name(format!("{name}{suffix}.{ext}"))
    }

    fn fail(path: &Path, e: impl std::fmt::Display) -> ModuleError {
        ModuleError::batch(format!("{}: {e}", path.display()))
    }

    /// Writes the histograms as `<file>.json`.
    pub fn write_json(&self, acc: &ProcessHists, axes: &[&Axis]) -> Result<PathBuf, ModuleError> {
        let path = self.path("", "json");
        let text =
            serde_json::to_vec_pretty(&acc.to_json(axes)).map_err(|e| Self::fail(&path, e))?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Self::fail(dir, e))?;
        }
        write_atomic(&path, &text).map_err(|e| Self::fail(&path, e))
    }

    /// One heatmap per process, `<file>_<process>.png`, titled "`title` — process".
    pub fn write_heatmaps(
        &self,
        acc: &ProcessHists,
        x: &Axis,
        y: &Axis,
        title: &str,
        z_title: &str,
    ) -> Result<Vec<PathBuf>, ModuleError> {
        acc.by_process
            .iter()
            .map(|(process, hist)| {
                let path = self.path(&format!("_{}", file_part(process)), "png");
                let map = Heatmap {
                    title: &format!("{title} — {process}"),
                    x,
                    y,
                    values: &hist.values,
                    z_title,
                };
                plot::heatmap(&path, &map).map_err(|e| Self::fail(&path, e))?;
                Ok(path)
            })
            .collect()
    }

    /// The processes stacked in one plot, `<file>.png`.
    pub fn write_stack(
        &self,
        acc: &ProcessHists,
        x: &Axis,
        title: &str,
        y_title: &str,
    ) -> Result<PathBuf, ModuleError> {
        let path = self.path("", "png");
        let stack = Stack {
            title,
            x,
            y_title,
            series: acc
                .by_process
                .iter()
                .map(|(p, h)| (p.as_str(), h.values.as_slice()))
                .collect(),
        };
        plot::stacked(&path, &stack).map_err(|e| Self::fail(&path, e))?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::context;

    #[test]
    fn names_are_relative_and_process_labels_are_safe_in_file_names() {
        let sink = Sink::new(SinkParams::default(), &context("/out")).unwrap();
        assert_eq!(sink.path("_a", "png"), Path::new("/out/test_a.png"));
        assert_eq!(file_part("h1h2 κλ=5/x"), "h1h2____5_x");
        let p = SinkParams {
            file: Some("/abs".into()),
            ..Default::default()
        };
        assert!(Sink::new(p, &context("/out")).is_err());
    }
}
