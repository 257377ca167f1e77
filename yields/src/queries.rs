//! Named queries in an analysis config, run at the end of a job over what it wrote:
//!
//! ```toml
//! [analysis]
//! samples = "configs/samples.toml"       # optional: the events view, weights, samples table
//! format = "markdown"                    # how results are printed and saved (default table)
//!
//! [analysis.tables]                      # optional plain tables; {out} = the job's output dir
//! ntuple = "{out}/ntuple.parquet"
//!
//! [analysis.queries]                     # run in the order written
//! yields = "SELECT process, SUM(weight) AS yield FROM events GROUP BY process ORDER BY process"
//! ```
//!
//! Each result is written to `{out}/queries/<name>.<ext>` in the chosen format and as CSV.
//! A query's result may be drawn (`[analysis.plots.<query>]`, [`crate::query_plot`]); a
//! working-point scan and ROC curves may follow the queries ([`crate::analysis_steps`]):
//! `[analysis.roc]` and any number of `[analysis.roc_<name>]`, each its own plot.

use crate::analysis_steps::{RocStep, ScanStep};
use crate::catalog::{Catalog, QueryResult};
use crate::error::{Result, YieldsError};
use crate::format::{Format, render};
use crate::query_plot::QueryPlot;
use crate::samples::SampleSet;
use hh4b_framework::anchors::Anchors;
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::error::did_you_mean;
use std::path::{Path, PathBuf};

const KEYS: [&str; 7] = [
    "samples", "format", "tables", "queries", "plots", "wp_scan", "roc",
];

/// The `[analysis]` section: what to register and which queries to run.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisQueries {
    /// The samples file, if any.
    pub samples: Option<PathBuf>,
    /// Output format of the printed and saved results.
    pub format: Format,
    /// Plain tables: name and file pattern (`{out}` stands for the job's output directory).
    pub tables: Vec<(String, String)>,
    /// Queries: name and SQL, in the order written.
    pub queries: Vec<(String, String)>,
    /// Plots of query results, by query name.
    pub plots: Vec<QueryPlot>,
    /// The working-point scan, run after the queries.
    pub wp_scan: Option<ScanStep>,
    /// The ROC plots, run last: `roc` and the `roc_<name>` ones, in the order written.
    pub rocs: Vec<(String, RocStep)>,
}

/// One query's result as text.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedResult {
    /// The query's name.
    pub name: String,
    /// The result rendered in the section's format.
    pub text: String,
    /// Where it was saved.
    pub file: PathBuf,
    /// Its plot, if it has one.
    pub plot: Option<PathBuf>,
}

impl AnalysisQueries {
    /// Reads the section, reporting every problem at once; its relative paths (the samples
    /// file, table patterns without `{out}`) are resolved by `anchors`.
    pub fn from_table(
        table: &toml::Table,
        anchors: &Anchors,
    ) -> std::result::Result<AnalysisQueries, Vec<String>> {
        let mut errors = Vec::new();
        for key in table.keys() {
            if !KEYS.contains(&key.as_str()) && !key.starts_with("roc_") {
                errors.push(format!(
                    "unknown key '{key}' (known: {}, roc_<name>){}",
                    KEYS.join(", "),
                    did_you_mean(key, KEYS)
                ));
            }
        }
        let samples = match table.get("samples") {
            None => None,
            Some(toml::Value::String(s)) => {
                Some(PathBuf::from(anchors.resolve("analysis.samples", s)))
            }
            Some(_) => {
                errors.push("samples must be a path".into());
                None
            }
        };
        let format = match table.get("format") {
            None => Format::Table,
            Some(toml::Value::String(s)) => s.parse().unwrap_or_else(|e| {
                errors.push(e);
                Format::Table
            }),
            Some(_) => {
                errors.push("format must be a string".into());
                Format::Table
            }
        };
        let strings = |key: &str, errors: &mut Vec<String>| -> Vec<(String, String)> {
            match table.get(key) {
                None => Vec::new(),
                Some(toml::Value::Table(t)) => t
                    .iter()
                    .filter_map(|(name, v)| match v {
                        toml::Value::String(s) => Some((name.clone(), s.clone())),
                        _ => {
                            errors.push(format!("{key}.{name} must be a string"));
                            None
                        }
                    })
                    .collect(),
                Some(_) => {
                    errors.push(format!("{key} must be a table of strings"));
                    Vec::new()
                }
            }
        };
        // The samples file is read now, so that a mistake in it fails before any event is read.
        if let Some(Err(e)) = samples.as_deref().map(SampleSet::from_path) {
            errors.push(e.to_string());
        }
        // `{out}` stands for the job's output directory, which is absolute.
        let tables: Vec<(String, String)> = strings("tables", &mut errors)
            .into_iter()
            .map(|(name, pattern)| match pattern.contains("{out}") {
                true => (name, pattern),
                false => {
                    let resolved = anchors.resolve(&format!("analysis.tables.{name}"), &pattern);
                    (name, resolved)
                }
            })
            .collect();
        let queries = strings("queries", &mut errors);
        let wp_scan = table
            .get("wp_scan")
            .and_then(|v| ScanStep::from_value(v).map_err(|e| errors.push(e)).ok());
        let rocs: Vec<(String, RocStep)> = table
            .iter()
            .filter(|(key, _)| *key == "roc" || key.starts_with("roc_"))
            .filter_map(|(key, v)| match RocStep::from_value(key, v) {
                Ok(step) => Some((key.clone(), step)),
                Err(e) => {
                    errors.push(e);
                    None
                }
            })
            .collect();
        let plots = query_plots(table.get("plots"), &queries, &mut errors);
        if queries.is_empty() && wp_scan.is_none() && rocs.is_empty() && errors.is_empty() {
            errors.push("nothing to run: no [analysis.queries], wp_scan or roc".into());
        }
        for (name, _) in tables.iter().chain(&queries) {
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                errors.push(format!("name '{name}' uses letters, digits and '_' only"));
            }
        }
        if errors.is_empty() {
            Ok(AnalysisQueries {
                samples,
                format,
                tables,
                queries,
                plots,
                wp_scan,
                rocs,
            })
        } else {
            Err(errors)
        }
    }

    /// Registers the samples and tables (with `{out}` = `out_dir`), runs every query, and saves
    /// each result under `out_dir/queries/`.
    pub fn run(&self, out_dir: &Path, threads: usize) -> Result<Vec<NamedResult>> {
        let mut catalog = Catalog::new(threads)?;
        let mut luminosity_fb = None;
        if let Some(path) = &self.samples {
            let set = SampleSet::from_path(path)?.in_job(out_dir);
            luminosity_fb = Some(set.luminosity_fb);
            catalog.register_samples(&set)?;
        }
        let out = out_dir.display().to_string();
        for (name, pattern) in &self.tables {
            catalog.register_files(name, &[pattern.replace("{out}", &out)])?;
        }
        let dir = out_dir.join("queries");
        std::fs::create_dir_all(&dir)
            .map_err(|e| YieldsError::Output(format!("cannot create {}: {e}", dir.display())))?;
        let mut results = Vec::new();
        for (name, sql) in &self.queries {
            let result = catalog.sql(name, sql)?;
            let plot = match self.plots.iter().find(|p| &p.query == name) {
                Some(p) => Some(p.draw(&result, out_dir)?),
                None => None,
            };
            results.push(self.save_result(&dir, name, "", &result, plot)?);
        }
        if let Some(step) = &self.wp_scan {
            let (summary, result, plot) = step.run(&catalog, out_dir)?;
            results.push(self.save_result(&dir, "wp_scan", &summary, &result, plot)?);
        }
        for (name, step) in &self.rocs {
            let (summary, result, plot) = step.run(&catalog, out_dir, luminosity_fb)?;
            results.push(self.save_result(&dir, name, &summary, &result, Some(plot))?);
        }
        Ok(results)
    }

    /// Saves `result` (after a `summary` line, if any) as `dir/<name>.<ext>` and as CSV.
    fn save_result(
        &self,
        dir: &Path,
        name: &str,
        summary: &str,
        result: &QueryResult,
        plot: Option<PathBuf>,
    ) -> Result<NamedResult> {
        let mut text = render(result, self.format)?;
        if !summary.is_empty() {
            text = format!("{summary}\n\n{text}");
        }
        let file = dir.join(format!("{name}.{}", self.format.extension()));
        save(&file, &text)?;
        if self.format != Format::Csv {
            save(
                &dir.join(format!("{name}.csv")),
                &render(result, Format::Csv)?,
            )?;
        }
        Ok(NamedResult {
            name: name.to_string(),
            text,
            file,
            plot,
        })
    }
}

/// `[analysis.plots]`: each key names a query of `queries`.
fn query_plots(
    value: Option<&toml::Value>,
    queries: &[(String, String)],
    errors: &mut Vec<String>,
) -> Vec<QueryPlot> {
    let table = match value {
        None => return Vec::new(),
        Some(toml::Value::Table(t)) => t,
        Some(_) => {
            errors.push("plots must be a table of [plots.<query>] tables".into());
            return Vec::new();
        }
    };
    let names: Vec<&str> = queries.iter().map(|(n, _)| n.as_str()).collect();
    table
        .iter()
        .filter_map(|(query, v)| {
            if !names.contains(&query.as_str()) {
                errors.push(format!(
                    "plots.{query}: no query '{query}' in [analysis.queries]{}",
                    did_you_mean(query, names.iter().copied())
                ));
                return None;
            }
            QueryPlot::from_value(query, v)
                .map_err(|e| errors.push(e))
                .ok()
        })
        .collect()
}

fn save(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, text.as_bytes())
        .map(|_| ())
        .map_err(|e| YieldsError::Output(format!("cannot write {}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn section_mistakes_are_all_reported() {
        let t: toml::Table = toml::from_str(
            "format = 'xml'\nsampels = 'x'\n[tables]\nbad-name = 'a'\n[queries]\nq = 1\n",
        )
        .unwrap();
        let errors = AnalysisQueries::from_table(&t, &Anchors::working())
            .unwrap_err()
            .join("\n");
        for needle in [
            "unknown format 'xml'",
            "unknown key 'sampels'",
            "queries.q must be a string",
            "bad-name",
        ] {
            assert!(errors.contains(needle), "{needle} missing from {errors}");
        }
    }

    #[test]
    fn plots_name_their_queries_and_rocs_may_be_several() {
        let t: toml::Table = toml::from_str(
            "[queries]\nshapes = 'SELECT 1 AS x, 2 AS y'\n\
             [plots.shapes]\nx = 'x'\ny = 'y'\n[plots.shapse]\nx = 'x'\ny = 'y'\n\
             [roc_boost]\nplot = 'b.png'\n[roc_boost.strategies]\na = 'SELECT 1'\n\
             [roc]\nplot = 'r.png'\n[roc.strategies]\na = 'SELECT 1'\n",
        )
        .unwrap();
        let errors = AnalysisQueries::from_table(&t, &Anchors::working())
            .unwrap_err()
            .join("\n");
        assert!(
            errors.contains("plots.shapse: no query 'shapse'") && errors.contains("shapes"),
            "{errors}"
        );
        let mut t = t;
        t["plots"].as_table_mut().unwrap().remove("shapse");
        let q = AnalysisQueries::from_table(&t, &Anchors::working()).unwrap();
        assert_eq!(q.plots.len(), 1);
        let rocs: Vec<&str> = q.rocs.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(rocs, ["roc_boost", "roc"]);
    }

    #[test]
    fn queries_keep_their_order() {
        let t: toml::Table = toml::from_str("[queries]\nz = 'SELECT 1'\na = 'SELECT 2'\n").unwrap();
        let q = AnalysisQueries::from_table(&t, &Anchors::working()).unwrap();
        assert_eq!(q.queries[0].0, "z");
        assert_eq!(q.format, Format::Table);
    }
}
