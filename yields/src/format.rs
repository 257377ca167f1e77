//! Query results as text: an aligned table for people, CSV, Markdown or JSON for everything else.

use crate::catalog::QueryResult;
use crate::error::{Result, YieldsError};
use datafusion::arrow::array::Array;
use datafusion::arrow::datatypes::DataType;
use datafusion::arrow::util::display::{ArrayFormatter, FormatOptions};
use hh4b_framework::report::Table;
use std::str::FromStr;

/// How results are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Columns aligned, numbers right, a rule under the header.
    Table,
    /// Comma-separated, header first, fields quoted where needed.
    Csv,
    /// A GitHub-flavoured Markdown table.
    Markdown,
    /// An array of objects, one per row; numbers and booleans as JSON values.
    Json,
}

impl FromStr for Format {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Format, String> {
        match s {
            "table" => Ok(Format::Table),
            "csv" => Ok(Format::Csv),
            "markdown" | "md" => Ok(Format::Markdown),
            "json" => Ok(Format::Json),
            other => Err(format!(
                "unknown format '{other}' (table, csv, markdown or json)"
            )),
        }
    }
}

impl Format {
    /// The file extension for this format.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Table => "txt",
            Format::Csv => "csv",
            Format::Markdown => "md",
            Format::Json => "json",
        }
    }
}

/// The result of a query: column names, and every cell as text (null as empty) with whether
/// its column is numeric or boolean (written bare in JSON).
struct Cells {
    names: Vec<String>,
    bare: Vec<bool>,
    rows: Vec<Vec<Option<String>>>,
}

fn cells(result: &QueryResult) -> Result<Cells> {
    let schema = &result.schema;
    let names = schema.fields().iter().map(|f| f.name().clone()).collect();
    let bare = schema
        .fields()
        .iter()
        .map(|f| f.data_type().is_numeric() || f.data_type() == &DataType::Boolean)
        .collect();
    let options = FormatOptions::default();
    let mut rows = Vec::new();
    for batch in &result.batches {
        let formatters = batch
            .columns()
            .iter()
            .map(|c| ArrayFormatter::try_new(c.as_ref(), &options))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| YieldsError::Output(e.to_string()))?;
        for i in 0..batch.num_rows() {
            rows.push(
                batch
                    .columns()
                    .iter()
                    .zip(&formatters)
                    .map(|(c, f)| c.is_valid(i).then(|| f.value(i).to_string()))
                    .collect(),
            );
        }
    }
    Ok(Cells { names, bare, rows })
}

/// Writes one query's result as text in `format`.
pub fn render(result: &QueryResult, format: Format) -> Result<String> {
    let c = cells(result)?;
    let text_rows = || {
        c.rows.iter().map(|r| {
            r.iter()
                .map(|v| v.clone().unwrap_or_default())
                .collect::<Vec<String>>()
        })
    };
    Ok(match format {
        Format::Table => {
            let header: Vec<&str> = c.names.iter().map(String::as_str).collect();
            let mut table = Table::new(&header);
            for r in text_rows() {
                table.row(r);
            }
            table.render()
        }
        Format::Csv => {
            let mut out = csv_line(&c.names);
            for r in text_rows() {
                out.push_str(&csv_line(&r));
            }
            out
        }
        Format::Markdown => {
            let mut out = format!("| {} |\n", c.names.join(" | "));
            let rules: Vec<&str> = c
                .bare
                .iter()
                .map(|&b| if b { "---:" } else { "---" })
                .collect();
            out.push_str(&format!("|{}|\n", rules.join("|")));
            for r in text_rows() {
                let escaped: Vec<String> =
                    r.iter().map(|v: &String| v.replace('|', "\\|")).collect();
                out.push_str(&format!("| {} |\n", escaped.join(" | ")));
            }
            out
        }
        Format::Json => {
            let objects: Vec<serde_json::Value> = c
                .rows
                .iter()
                .map(|r| {
                    let fields = c.names.iter().zip(&c.bare).zip(r).map(|((n, &bare), v)| {
                        let value = match v {
                            None => serde_json::Value::Null,
                            Some(text) if bare => serde_json::from_str(text)
                                .unwrap_or_else(|_| serde_json::Value::String(text.clone())),
                            Some(text) => serde_json::Value::String(text.clone()),
                        };
                        (n.clone(), value)
                    });
                    serde_json::Value::Object(fields.collect())
                })
                .collect();
            let mut text = serde_json::to_string_pretty(&objects)
                .map_err(|e| YieldsError::Output(e.to_string()))?;
            text.push('\n');
            text
        }
    })
}

fn csv_line(fields: &[String]) -> String {
    let quoted: Vec<String> = fields
        .iter()
        .map(|f| {
            if f.contains([',', '"', '\n']) {
                format!("\"{}\"", f.replace('"', "\"\""))
            } else {
                f.clone()
            }
        })
        .collect();
    quoted.join(",") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use datafusion::arrow::array::{Float64Array, RecordBatch, StringArray};
    use datafusion::arrow::datatypes::{Field, Schema};
    use std::sync::Arc;

    fn schema() -> Arc<Schema> {
        Arc::new(Schema::new(vec![
            Field::new("process", DataType::Utf8, true),
            Field::new("yield", DataType::Float64, true),
        ]))
    }

    fn example() -> QueryResult {
        let batch = RecordBatch::try_new(
            schema(),
            vec![
                Arc::new(StringArray::from(vec![Some("hh4b"), Some("a,b|c")])),
                Arc::new(Float64Array::from(vec![Some(20.5), None])),
            ],
        )
        .unwrap();
        QueryResult {
            schema: schema(),
            batches: vec![batch],
        }
    }

    #[test]
    fn every_format() {
        let b = example();
        assert_eq!(
            render(&b, Format::Csv).unwrap(),
            "process,yield\nhh4b,20.5\n\"a,b|c\",\n"
        );
        assert_eq!(
            render(&b, Format::Markdown).unwrap(),
            "| process | yield |\n|---|---:|\n| hh4b | 20.5 |\n| a,b\\|c |  |\n"
        );
        let json: serde_json::Value =
            serde_json::from_str(&render(&b, Format::Json).unwrap()).unwrap();
        assert_eq!(json[0]["yield"], serde_json::json!(20.5));
        assert_eq!(json[1]["yield"], serde_json::Value::Null);
        let table = render(&b, Format::Table).unwrap();
        assert!(table.starts_with("process  yield\n"), "{table}");
        assert_eq!("md".parse::<Format>(), Ok(Format::Markdown));
        assert!("xml".parse::<Format>().is_err());
    }

    #[test]
    fn empty_result_keeps_its_header() {
        let empty = QueryResult {
            schema: schema(),
            batches: Vec::new(),
        };
        assert_eq!(render(&empty, Format::Csv).unwrap(), "process,yield\n");
        assert_eq!(render(&empty, Format::Json).unwrap(), "[]\n");
    }
}
