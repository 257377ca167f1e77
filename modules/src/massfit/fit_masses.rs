//! The stand-alone fitting job behind `hh4b fit-masses`: ParquetSource → MassFit →
//! ParquetOutput, then the products renamed from `fit.m1` to `m1` so studies outside the
//! framework read plain column names.

use crate::registry;
use hh4b_framework::arrow::array::{Array, AsArray, RecordBatch, RecordBatchReader};
use hh4b_framework::arrow::datatypes::{Field, Schema};
use hh4b_framework::atomic_file::AtomicFile;
use hh4b_framework::executor::{RunOptions, run};
use hh4b_framework::{Config, FrameworkError, Job};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The scores column read when none is named.
pub const DEFAULT_COLUMN: &str = "scores";

/// The products written, in this order.
pub const PRODUCTS: [&str; 6] = ["m1", "m2", "status", "chi2", "maxbin_m1", "maxbin_m2"];

/// The label of the fit in the job (the prefix stripped from the output's columns).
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
    let io = |what: &dyn std::fmt::Display, e: &dyn std::fmt::Display| {
        FrameworkError::Io(format!("{what}: {e}"))
    };
    let name = output
        .file_name()
        .ok_or_else(|| FrameworkError::Io(format!("{}: not a file name", output.display())))?
        .to_string_lossy()
        .into_owned();
    let dir = output
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // The job writes `fit.*` columns into a hidden work directory beside the output.
    let work = dir.join(format!(".{name}.fit-masses"));
    let text = job_config(input, column, threads, "fit.parquet");
    let job = Job::build(Config::from_toml_str(&text)?, &registry(), work.clone())?;
    let ran = run(
        job,
        &RunOptions {
            progress,
            no_report_files: true,
        },
    )
    .and_then(|_| strip_label(&work.join("fit.parquet"), output));
    let cleaned = std::fs::remove_dir_all(&work);
    let summary = ran?;
    cleaned.map_err(|e| io(&work.display(), &e))?;
    Ok(summary)
}

/// Copies `from` to `to` with the `fit.` prefix dropped from the column names, counting the
/// statuses on the way.
fn strip_label(from: &Path, to: &Path) -> Result<FitMassesSummary, FrameworkError> {
    let fail = |path: &Path, e: &dyn std::fmt::Display| {
        FrameworkError::Io(format!("{}: {e}", path.display()))
    };
    let file = std::fs::File::open(from).map_err(|e| fail(from, &e))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.with_batch_size(8192).build())
        .map_err(|e| fail(from, &e))?;
    let prefix = format!("{LABEL}.");
    let fields: Vec<Field> = reader
        .schema()
        .fields()
        .iter()
        .map(|f| {
            let plain = f.name().strip_prefix(&prefix).unwrap_or(f.name());
            f.as_ref().clone().with_name(plain)
        })
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let properties = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .build();
    let target = AtomicFile::create(to).map_err(|e| fail(to, &e))?;
    let mut writer =
        ArrowWriter::try_new(target, schema.clone(), Some(properties)).map_err(|e| fail(to, &e))?;
    let mut summary = FitMassesSummary {
        rows: 0,
        statuses: BTreeMap::new(),
        output: to.to_path_buf(),
    };
    for batch in reader {
        let batch = batch.map_err(|e| fail(from, &e))?;
        let renamed = RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
            .map_err(|e| fail(to, &e))?;
        if let Some(status) = renamed.column_by_name("status") {
            let status = status.as_string::<i32>();
            for i in (0..status.len()).filter(|&i| status.is_valid(i)) {
                *summary
                    .statuses
                    .entry(status.value(i).to_string())
                    .or_default() += 1;
            }
        }
        summary.rows += renamed.num_rows() as u64;
        writer.write(&renamed).map_err(|e| fail(to, &e))?;
    }
    let target = writer.into_inner().map_err(|e| fail(to, &e))?;
    target.commit().map_err(|e| fail(to, &e))?;
    Ok(summary)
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
