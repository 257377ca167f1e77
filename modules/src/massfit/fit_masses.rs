//! The stand-alone fitting job behind `hh4b fit-masses`: ParquetSource → MassFit →
//! ParquetOutput, which writes the products as `m1`, ... (not `fit.m1`) so studies outside
//! the framework read plain column names.

use crate::registry;
use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::executor::{RunOptions, run};
use hh4b_framework::{Config, FrameworkError, Job};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The scores column read when none is named.
pub const DEFAULT_COLUMN: &str = "scores";

/// The products written, in this order.
pub const PRODUCTS: [&str; 6] = ["m1", "m2", "status", "chi2", "maxbin_m1", "maxbin_m2"];

/// The label of the fit in the job (the prefix the output strips from its columns).
const LABEL: &str = "fit";

/// What a `fit-masses` run did.
#[derive(Debug, Clone, PartialEq)]
pub struct FitMassesSummary {
    /// Rows fitted (one per input row).
    pub rows: u64,
    /// Rows per `status` value.
    pub statuses: BTreeMap<String, u64>,
    /// The file written.
    pub output: PathBuf,
}

/// The job config: read `column` from `input`, fit it, write the products to `file` in the
/// output directory.
pub fn job_config(input: &Path, column: &str, threads: usize, file: &str) -> String {
    // A JSON string literal is a valid TOML basic string (same escapes).
    let quote = |s: &str| serde_json::Value::String(s.to_string()).to_string();
    let columns: Vec<String> = PRODUCTS
        .iter()
        .map(|p| quote(&format!("{LABEL}.{p}")))
        .collect();
    format!(
        "[process]\nname = \"fit-masses\"\nthreads = {threads}\n\
         [source]\ntype = \"ParquetSource\"\nfiles = [{input}]\ncolumns = [{col}]\n\
         [modules.{LABEL}]\ntype = \"MassFit\"\nscores = {col}\n\
         [modules.write]\ntype = \"ParquetOutput\"\nfile = {file}\ncolumns = [{columns}]\n\
         strip_prefix = \"{LABEL}.\"\n\
         [paths]\nfit = [\"{LABEL}\"]\n[endpaths]\nwrite = [\"write\"]\n",
        input = quote(&input.to_string_lossy()),
        col = quote(column),
        file = quote(file),
        columns = columns.join(", "),
    )
}

/// Fits every row of `input` (scores in `column`) and writes [`PRODUCTS`] per row to
/// `output`, which appears only once complete.
pub fn fit_masses(
    input: &Path,
    output: &Path,
    column: &str,
    threads: usize,
    progress: bool,
) -> Result<FitMassesSummary, FrameworkError> {
    let name = output
        .file_name()
        .ok_or_else(|| FrameworkError::Io(format!("{}: not a file name", output.display())))?
        .to_string_lossy()
        .into_owned();
    let dir = output
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let text = job_config(input, column, threads, &name);
    let job = Job::build(
        Config::from_toml_str(&text)?,
        &registry(),
        dir.to_path_buf(),
    )?;
    let ran = run(
        job,
        &RunOptions {
            progress,
            no_report_files: true,
            ..Default::default()
        },
    )?;
    Ok(FitMassesSummary {
        rows: ran.trig.events_read,
        statuses: count_statuses(output)?,
        output: output.to_path_buf(),
    })
}

/// Rows per value of the `status` column of the written file.
fn count_statuses(path: &Path) -> Result<BTreeMap<String, u64>, FrameworkError> {
    let fail = |e: &dyn std::fmt::Display| FrameworkError::Io(format!("{}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| fail(&e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fail(&e))?;
    let index = builder.schema().index_of("status").map_err(|e| fail(&e))?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [index]);
    let reader = builder
        .with_projection(mask)
        .build()
        .map_err(|e| fail(&e))?;
    let mut statuses = BTreeMap::new();
    for batch in reader {
        let batch = batch.map_err(|e| fail(&e))?;
        let status = batch.column(0).as_string::<i32>();
        for i in (0..status.len()).filter(|&i| status.is_valid(i)) {
            *statuses.entry(status.value(i).to_string()).or_default() += 1;
        }
    }
    Ok(statuses)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_job_config_is_valid_and_quotes_paths() {
        let text = job_config(
            Path::new("dir with \"quote\"/in.parquet"),
            "part.scores",
            2,
            "fit.parquet",
        );
        let config = Config::from_toml_str(&text).unwrap();
        assert_eq!(config.process.name, "fit-masses");
        assert!(
            text.contains(r#"files = ["dir with \"quote\"/in.parquet"]"#),
            "{text}"
        );
    }

    #[test]
    fn a_missing_input_is_an_error_naming_it() {
        let out = std::env::temp_dir().join(format!("hh4b-fm-{}.parquet", std::process::id()));
        let err = fit_masses(Path::new("no/such.parquet"), &out, DEFAULT_COLUMN, 1, false)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no/such.parquet"), "{err}");
        assert!(!out.exists());
    }
}
