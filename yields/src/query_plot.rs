//! A query's result drawn as curves, so that a validation table comes with its figure:
//!
//! ```toml
//! [analysis.plots.boost_shapes]   # draws the result of [analysis.queries].boost_shapes
//! x = "pt"                        # columns of that result (any numeric type)
//! y = "fraction"                  # or several: y = ["share_d", "share_d_qcd"]
//! error = "error"                 # optional (one y only): a band from y − error to y + error
//! series = "process"              # optional: one curve per value of this column
//! title = "p_T^max of b-hadron pairs"   # optional; x_title, y_title default to the columns
//! log_y = false                   # optional
//! file = "boost_shapes.png"       # optional, under the job's output directory
//! ```
//!
//! A curve is drawn per value of `series` and per y column ("qcd: share_d"). Rows with a null x
//! or y are left out of their curve; a result with no rows gives an empty chart (the table
//! beside it says why), not an error.

use crate::catalog::QueryResult;
use crate::error::{Result, YieldsError};
use datafusion::arrow::array::{Array, ArrayRef, Float64Array, StringArray};
use datafusion::arrow::compute::cast;
use datafusion::arrow::datatypes::DataType;
use hh4b_plot::{Axis, Band, LineChart, Series, line_chart};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `[analysis.plots.<query>]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlotSpec {
    x: String,
    y: Columns,
    #[serde(default)]
    error: Option<String>,
    #[serde(default)]
    series: Option<String>,
    #[serde(default)]
    title: Option<String>,
    #[serde(default)]
    x_title: Option<String>,
    #[serde(default)]
    y_title: Option<String>,
    #[serde(default)]
    log_y: bool,
    #[serde(default)]
    file: Option<String>,
}

/// One column or several.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
enum Columns {
    One(String),
    Several(Vec<String>),
}

impl Columns {
    fn names(&self) -> &[String] {
        match self {
            Columns::One(n) => std::slice::from_ref(n),
            Columns::Several(n) => n,
        }
    }
}

/// The plot of one query's result.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryPlot {
    /// The query whose result is drawn.
    pub query: String,
    spec: PlotSpec,
}

impl QueryPlot {
    /// Reads `[analysis.plots.<query>]`.
    pub fn from_value(query: &str, value: &toml::Value) -> std::result::Result<QueryPlot, String> {
        let spec: PlotSpec = value
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| format!("plots.{query}: {}", e.message()))?;
        match (spec.y.names().len(), &spec.error) {
            (0, _) => return Err(format!("plots.{query}.y: no column")),
            (2.., Some(_)) => {
                return Err(format!("plots.{query}: error goes with one y column"));
            }
            _ => {}
        }
        Ok(QueryPlot {
            query: query.to_string(),
            spec,
        })
    }

    /// The PNG's name under the job's output directory.
    pub fn file(&self) -> String {
        self.spec
            .file
            .clone()
            .unwrap_or_else(|| format!("{}.png", self.query))
    }

    /// Draws `result` into `out_dir`/[`Self::file`] and returns the path.
    pub fn draw(&self, result: &QueryResult, out_dir: &Path) -> Result<PathBuf> {
        let s = &self.spec;
        let series = self.series(result)?;
        let y_title = s.y_title.clone().unwrap_or_else(|| s.y.names().join(", "));
        let chart = LineChart {
            title: s.title.clone().unwrap_or_else(|| self.query.clone()),
            x: Axis::linear(s.x_title.clone().unwrap_or_else(|| s.x.clone())),
            y: match s.log_y {
                true => Axis::log(y_title),
                false => Axis::linear(y_title),
            },
            series,
            markers: Vec::new(),
        };
        let path = out_dir.join(self.file());
        line_chart(&path, &[chart]).map_err(|e| YieldsError::Output(e.to_string()))?;
        Ok(path)
    }

    /// The curves: one per value of `series` (in order of first appearance) and y column.
    fn series(&self, result: &QueryResult) -> Result<Vec<Series>> {
        let s = &self.spec;
        let mut curves: Vec<Series> = Vec::new();
        for batch in &result.batches {
            let column = |name: &str| {
                batch.column_by_name(name).ok_or_else(|| {
                    let known: Vec<String> = result
                        .schema
                        .fields()
                        .iter()
                        .map(|f| f.name().clone())
                        .collect();
                    YieldsError::Result(format!(
                        "plots.{}: the query gives no column '{name}' (it gives {})",
                        self.query,
                        known.join(", ")
                    ))
                })
            };
            let x = self.numbers(column(&s.x)?, &s.x)?;
            let ys =
                s.y.names()
                    .iter()
                    .map(|n| Ok((n, self.numbers(column(n)?, n)?)))
                    .collect::<Result<Vec<_>>>()?;
            let error = match &s.error {
                Some(e) => Some(self.numbers(column(e)?, e)?),
                None => None,
            };
            let names = match &s.series {
                Some(n) => Some(self.labels(column(n)?, n)?),
                None => None,
            };
            for row in 0..batch.num_rows() {
                for (y_name, y) in &ys {
                    if x.is_null(row) || y.is_null(row) {
                        continue;
                    }
                    let group = match &names {
                        Some(n) if n.is_null(row) => Some("(null)"),
                        Some(n) => Some(n.value(row)),
                        None => None,
                    };
                    let name = match (group, ys.len()) {
                        (Some(g), 1) => g.to_string(),
                        (Some(g), _) => format!("{g}: {y_name}"),
                        (None, _) => y_name.to_string(),
                    };
                    let k = match curves.iter().position(|c| c.name == name) {
                        Some(k) => k,
                        None => {
                            curves.push(Series {
                                name,
                                points: Vec::new(),
                                band: Vec::new(),
                            });
                            curves.len() - 1
                        }
                    };
                    let (xv, yv) = (x.value(row), y.value(row));
                    curves[k].points.push((xv, yv));
                    if let Some(e) = error.as_ref().filter(|e| !e.is_null(row)) {
                        let e = e.value(row).abs();
                        curves[k].band.push(Band {
                            x: xv,
                            low: yv - e,
                            high: yv + e,
                        });
                    }
                }
            }
        }
        Ok(curves)
    }

    fn numbers(&self, column: &ArrayRef, name: &str) -> Result<Float64Array> {
        if !column.data_type().is_numeric() {
            return Err(YieldsError::Result(format!(
                "plots.{}: column '{name}' is {}, not a number",
                self.query,
                column.data_type()
            )));
        }
        let cast = cast(column, &DataType::Float64)
            .map_err(|e| YieldsError::Result(format!("plots.{}: {name}: {e}", self.query)))?;
        Ok(cast
            .as_any()
            .downcast_ref::<Float64Array>()
            .expect("cast to Float64 gives a Float64Array")
            .clone())
    }

    fn labels(&self, column: &ArrayRef, name: &str) -> Result<StringArray> {
        let cast = cast(column, &DataType::Utf8)
            .map_err(|e| YieldsError::Result(format!("plots.{}: {name}: {e}", self.query)))?;
        Ok(cast
            .as_any()
            .downcast_ref::<StringArray>()
            .expect("cast to Utf8 gives a StringArray")
            .clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use datafusion::arrow::array::{Int64Array, RecordBatch};
    use std::sync::Arc;

    fn value(text: &str) -> toml::Value {
        toml::Value::Table(toml::from_str(text).unwrap())
    }

    fn result() -> QueryResult {
        let batch = RecordBatch::try_from_iter([
            (
                "process",
                Arc::new(StringArray::from(vec!["hh4b", "qcd", "hh4b", "qcd"])) as ArrayRef,
            ),
            ("pt", Arc::new(Int64Array::from(vec![150, 150, 250, 250]))),
            (
                "fraction",
                Arc::new(Float64Array::from(vec![
                    Some(0.6),
                    Some(0.7),
                    Some(0.4),
                    None,
                ])),
            ),
            (
                "error",
                Arc::new(Float64Array::from(vec![0.1, 0.1, 0.05, 0.0])),
            ),
        ])
        .unwrap();
        QueryResult {
            schema: batch.schema(),
            batches: vec![batch],
        }
    }

    #[test]
    fn one_curve_per_series_value_with_its_band() {
        let p = QueryPlot::from_value(
            "shapes",
            &value("x = 'pt'\ny = 'fraction'\nerror = 'error'\nseries = 'process'\n"),
        )
        .unwrap();
        assert_eq!(p.file(), "shapes.png");
        let curves = p.series(&result()).unwrap();
        assert_eq!(curves.len(), 2);
        assert_eq!(curves[0].name, "hh4b");
        assert_eq!(curves[0].points, [(150.0, 0.6), (250.0, 0.4)]);
        assert!((curves[0].band[1].low - 0.35).abs() < 1e-12);
        assert!((curves[0].band[1].high - 0.45).abs() < 1e-12);
        // The null fraction is left out.
        assert_eq!(curves[1].points, [(150.0, 0.7)]);
        let dir = tempfile::tempdir().unwrap();
        let png = p.draw(&result(), dir.path()).unwrap();
        assert!(std::fs::metadata(png).unwrap().len() > 1000);
    }

    #[test]
    fn several_y_columns_are_several_curves() {
        let p = QueryPlot::from_value(
            "q",
            &value("x = 'pt'\ny = ['fraction', 'error']\nseries = 'process'\n"),
        )
        .unwrap();
        let names: Vec<String> = p
            .series(&result())
            .unwrap()
            .into_iter()
            .map(|c| c.name)
            .collect();
        assert_eq!(
            names,
            [
                "hh4b: fraction",
                "hh4b: error",
                "qcd: fraction",
                "qcd: error"
            ]
        );
    }

    #[test]
    fn mistakes_name_the_plot_and_the_column() {
        let e = QueryPlot::from_value("q", &value("x = 'pt'\ny = 'f'\nlogy = true\n")).unwrap_err();
        assert!(
            e.contains("plots.q") && e.contains("unknown field `logy`"),
            "{e}"
        );
        let p = QueryPlot::from_value("q", &value("x = 'pt'\ny = 'yield'\n")).unwrap();
        let e = p.series(&result()).unwrap_err().to_string();
        assert!(
            e.contains("no column 'yield'") && e.contains("fraction"),
            "{e}"
        );
        let e = QueryPlot::from_value("q", &value("x = 'pt'\ny = ['a', 'b']\nerror = 'e'\n"))
            .unwrap_err();
        assert!(e.contains("one y column"), "{e}");
        let p = QueryPlot::from_value("q", &value("x = 'process'\ny = 'fraction'\n")).unwrap();
        let e = p.series(&result()).unwrap_err().to_string();
        assert!(e.contains("'process' is Utf8, not a number"), "{e}");
    }
}
