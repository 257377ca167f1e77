//! The working-point scan and the ROC curves of an `[analysis]` section, run after its
//! queries on the same tables:
//!
//! ```toml
//! [analysis.wp_scan]             # as `hh4b wp-scan`
//! score = "d_qcd"
//! region = "in_ellipse(m1, m2, 125, 125, 15, 10)"   # the default
//! where = "path_p4j3b"           # optional selection; also from, bkg_unc, min_background,
//! plot = "wp_scan.png"           # thresholds, loose_process + loose_window; plot under {out}
//!
//! [analysis.roc]                 # as `hh4b roc`
//! plot = "roc.png"
//! matched_signal = [0.25, 0.5, 0.75]   # fractions of the smallest loosest s (the default)
//! [analysis.roc.strategies]      # NAME = a query giving score, weight, is_signal
//! jetfree = "SELECT d AS score, weight, is_signal FROM events"
//!
//! [analysis.roc_boost]           # more ROC plots: any roc_<name>, results named so
//! plot = "roc_boost.png"
//! ```
//!
//! The scan's result is the yield of every process in the region at the optimum; the ROC's is
//! the background each strategy keeps at equal signal yields, so strategies compare at a glance.

use crate::catalog::{Catalog, QueryResult};
use crate::error::{Result, YieldsError};
use crate::roc::{RocCurve, Strategy, plot_roc, roc_curves};
use crate::working_point::{
    DEFAULT_REGION, LooseWindow, ScanRequest, ScanResult, default_thresholds, plot_scan, scan,
};
use datafusion::arrow::array::{ArrayRef, Float64Array, RecordBatch, StringArray};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `[analysis.wp_scan]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanSpec {
    score: String,
    #[serde(default = "default_region")]
    region: String,
    #[serde(default, rename = "where")]
    selection: Option<String>,
    #[serde(default = "default_table")]
    from: String,
    #[serde(default)]
    bkg_unc: f64,
    #[serde(default)]
    min_background: f64,
    #[serde(default)]
    thresholds: Vec<f64>,
    #[serde(default)]
    loose_process: Option<String>,
    #[serde(default)]
    loose_window: Option<String>,
    #[serde(default)]
    plot: Option<String>,
}

fn default_region() -> String {
    DEFAULT_REGION.to_string()
}

fn default_table() -> String {
    "events".to_string()
}

/// `[analysis.roc]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RocSpec {
    plot: String,
    strategies: toml::Table,
    #[serde(default = "default_matched")]
    matched_signal: Vec<f64>,
}

fn default_matched() -> Vec<f64> {
    vec![0.25, 0.5, 0.75]
}

/// The working-point scan of an analysis section.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanStep {
    /// What to scan.
    pub request: ScanRequest,
    /// The PNG, relative to the job's output directory.
    pub plot: Option<String>,
}

/// The ROC curves of an analysis section.
#[derive(Debug, Clone, PartialEq)]
pub struct RocStep {
    /// The strategies, in the order written.
    pub strategies: Vec<Strategy>,
    /// The PNG, relative to the job's output directory.
    pub plot: String,
    /// Signal yields at which backgrounds are compared, as fractions of the smallest of the
    /// strategies' loosest signal yields.
    pub matched_signal: Vec<f64>,
}

fn spec<T: serde::de::DeserializeOwned>(
    key: &str,
    value: &toml::Value,
) -> std::result::Result<T, String> {
    value
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| format!("{key}: {}", e.message()))
}

impl ScanStep {
    /// Reads `[analysis.wp_scan]`.
    pub fn from_value(value: &toml::Value) -> std::result::Result<ScanStep, String> {
        let s: ScanSpec = spec("wp_scan", value)?;
        let loose = match (s.loose_process, s.loose_window) {
            (Some(process), Some(window)) => Some(LooseWindow { process, window }),
            (None, None) => None,
            _ => return Err("wp_scan: loose_process and loose_window go together".into()),
        };
        Ok(ScanStep {
            request: ScanRequest {
                table: s.from,
                score: s.score,
                region: s.region,
                selection: s.selection,
                thresholds: match s.thresholds.is_empty() {
                    true => default_thresholds(),
                    false => s.thresholds,
                },
                rel_unc_background: s.bkg_unc,
                min_background: s.min_background,
                loose,
            },
            plot: s.plot,
        })
    }

    /// Scans, draws the plot under `out_dir`, and returns the yields at the optimum with a
    /// one-line summary, and the plot's path.
    pub fn run(
        &self,
        catalog: &Catalog,
        out_dir: &Path,
    ) -> Result<(String, QueryResult, Option<PathBuf>)> {
        let result = scan(catalog, &self.request)?;
        let plot = match &self.plot {
            Some(name) => {
                let path = out_dir.join(name);
                plot_scan(&path, &result)?;
                Some(path)
            }
            None => None,
        };
        Ok((self.summary(&result), at_optimum(&result)?, plot))
    }

    fn summary(&self, result: &ScanResult) -> String {
        let mut line = match &result.best {
            Some(b) => format!(
                "optimum: {} > {:.7} in {}: s = {:.4}, b = {:.4}, Z_A = {}",
                self.request.score,
                b.threshold,
                self.request.region,
                b.signal,
                b.background,
                z_a(b.significance)
            ),
            None => "optimum: none (no threshold has s > 0 and b above the floor)".to_string(),
        };
        if let Some(tf) = result.transfer {
            line += &format!(" (transfer factor {:.5} ± {:.5})", tf.value, tf.uncertainty);
        }
        line
    }
}

/// Z_A as the summary prints it; undefined where s or b is not positive (`best_working_point`
/// never picks such a point, but a `ScanResult` may be built by hand).
fn z_a(significance: Option<f64>) -> String {
    match significance {
        Some(z) => format!("{z:.4}"),
        None => "n/a (s or b is not positive)".to_string(),
    }
}

/// Each process's yield in the region at the optimum (no rows if there is none).
fn at_optimum(result: &ScanResult) -> Result<QueryResult> {
    let index = result
        .best
        .and_then(|b| result.thresholds.iter().position(|&t| t == b.threshold));
    let rows: Vec<(&str, f64)> = match index {
        Some(i) => result
            .processes
            .iter()
            .map(|p| (p.name.as_str(), p.passing[i]))
            .collect(),
        None => Vec::new(),
    };
    table(vec![
        (
            "process",
            Arc::new(StringArray::from_iter_values(rows.iter().map(|r| r.0))) as ArrayRef,
        ),
        (
            "yield",
            Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.1))),
        ),
    ])
}

fn table(columns: Vec<(&str, ArrayRef)>) -> Result<QueryResult> {
    let batch = RecordBatch::try_from_iter(columns)
        .map_err(|e| YieldsError::Result(format!("result table: {e}")))?;
    Ok(QueryResult {
        schema: batch.schema(),
        batches: vec![batch],
    })
}

impl RocStep {
    /// Reads `[analysis.<key>]` (`roc` or `roc_<name>`).
    pub fn from_value(key: &str, value: &toml::Value) -> std::result::Result<RocStep, String> {
        let s: RocSpec = spec(key, value)?;
        let strategies = s
            .strategies
            .iter()
            .map(|(name, sql)| match sql {
                toml::Value::String(sql) => Ok(Strategy {
                    name: name.clone(),
                    sql: sql.clone(),
                }),
                _ => Err(format!(
                    "{key}.strategies.{name} must be a query (a string)"
                )),
            })
            .collect::<std::result::Result<Vec<_>, String>>()?;
        if strategies.is_empty() {
            return Err(format!("{key}.strategies: no strategy"));
        }
        if s.matched_signal.iter().any(|f| !(*f > 0.0 && *f <= 1.0)) {
            return Err(format!("{key}.matched_signal: fractions in (0, 1]"));
        }
        Ok(RocStep {
            strategies,
            plot: s.plot,
            matched_signal: s.matched_signal,
        })
    }

    /// Computes and draws the curves; returns a summary line (naming the strategies without a
    /// curve), the backgrounds at matched signal yields and the plot's path.
    pub fn run(
        &self,
        catalog: &Catalog,
        out_dir: &Path,
        luminosity_fb: Option<f64>,
    ) -> Result<(String, QueryResult, PathBuf)> {
        let curves = roc_curves(catalog, &self.strategies)?;
        let path = out_dir.join(&self.plot);
        plot_roc(&path, &curves, luminosity_fb)?;
        let mut summary = "background kept at equal signal yields".to_string();
        for c in &curves {
            if let Some(why) = &c.missing {
                summary += &format!("; no curve for {}: {why}", c.name);
            }
        }
        Ok((summary, matched(&curves, &self.matched_signal)?, path))
    }
}

/// The background each curve keeps at its tightest point that still has signal ≥ each target;
/// targets are `fractions` of the smallest loosest signal yield, so every curve reaches them.
/// A strategy without a curve has an empty (null) column.
fn matched(curves: &[RocCurve], fractions: &[f64]) -> Result<QueryResult> {
    let reach = curves
        .iter()
        .filter_map(|c| c.points.first().map(|p| p.signal.value))
        .fold(f64::INFINITY, f64::min);
    // Four significant digits, as people read them; rounded down, so that a target of the whole
    // reach (or of one event's yield) is still reached.
    let round = |x: f64| match x > 0.0 {
        true => {
            let scale = 10f64.powi(3 - x.log10().floor() as i32);
            (x * scale).floor() / scale
        }
        false => x,
    };
    let targets: Vec<f64> = fractions.iter().map(|f| round(f * reach)).collect();
    let mut columns: Vec<(String, ArrayRef)> = vec![(
        "signal".to_string(),
        Arc::new(Float64Array::from(targets.clone())),
    )];
    for c in curves {
        let background: Vec<Option<f64>> = targets
            .iter()
            .map(|&s| {
                c.points
                    .iter()
                    .rev()
                    .find(|p| p.signal.value >= s)
                    .map(|p| p.background.value)
            })
            .collect();
        columns.push((
            format!("background_{}", c.name),
            Arc::new(Float64Array::from(background)),
        ));
    }
    table(
        columns
            .iter()
            .map(|(n, a)| (n.as_str(), a.clone()))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str) -> toml::Value {
        toml::Value::Table(toml::from_str(text).unwrap())
    }

    #[test]
    fn scan_defaults_and_mistakes() {
        let s = ScanStep::from_value(&value("score = 'd'\nplot = 'wp.png'\n")).unwrap();
        assert_eq!(s.request.region, DEFAULT_REGION);
        assert_eq!(s.request.table, "events");
        assert_eq!(s.request.thresholds, default_thresholds());
        assert_eq!(s.plot.as_deref(), Some("wp.png"));
        let e = ScanStep::from_value(&value("score = 'd'\nregoin = 'x'\n")).unwrap_err();
        assert!(e.contains("unknown field `regoin`"), "{e}");
        let e = ScanStep::from_value(&value("score = 'd'\nloose_process = 'qcd'\n")).unwrap_err();
        assert!(e.contains("go together"), "{e}");
    }

    #[test]
    fn the_summary_says_why_z_a_is_missing() {
        let step = ScanStep::from_value(&value("score = 'd'\n")).unwrap();
        let point = |signal: f64, significance: Option<f64>| hh4b_stats::WorkingPoint {
            threshold: 0.5,
            signal,
            background: 4.0,
            significance,
        };
        let result = |best| ScanResult {
            thresholds: vec![0.5],
            processes: Vec::new(),
            points: vec![best],
            best: Some(best),
            transfer: None,
        };
        let line = step.summary(&result(point(2.0, Some(0.9634))));
        assert!(
            line.ends_with("s = 2.0000, b = 4.0000, Z_A = 0.9634"),
            "{line}"
        );
        let line = step.summary(&result(point(0.0, None)));
        assert!(
            line.ends_with("Z_A = n/a (s or b is not positive)") && !line.contains("NaN"),
            "{line}"
        );
    }

    #[test]
    fn roc_keeps_the_order_and_checks_fractions() {
        let r = RocStep::from_value(
            "roc",
            &value("plot = 'roc.png'\n[strategies]\nz = 'SELECT 1'\na = 'SELECT 2'\n"),
        )
        .unwrap();
        let names: Vec<&str> = r.strategies.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["z", "a"]);
        assert_eq!(r.matched_signal, [0.25, 0.5, 0.75]);
        let e = RocStep::from_value(
            "roc_boost",
            &value("plot = 'r.png'\nmatched_signal = [1.5]\n[strategies]\na = 'SELECT 1'\n"),
        )
        .unwrap_err();
        assert!(
            e.contains("roc_boost.matched_signal") && e.contains("(0, 1]"),
            "{e}"
        );
    }
}
