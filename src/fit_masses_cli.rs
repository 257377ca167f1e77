//! `hh4b fit-masses`: (m̂1, m̂2) per row of a Parquet file of classifier scores, through a
//! one-off job (ParquetSource → MassFit → ParquetOutput) that writes the products as `m1`,
//! ... (not `fit.m1`) so that studies outside the framework read plain column names.

use crate::job_table::{document, int, output_place, string, strings, table};
use anyhow::{Context, Result};
use clap::Args;
use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::executor::{RunOptions, run};
use hh4b_framework::{Config, Job};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The products written, in this order.
const PRODUCTS: [&str; 6] = ["m1", "m2", "status", "chi2", "maxbin_m1", "maxbin_m2"];

/// The label of the fit in the job (the prefix the output strips from its columns).
const LABEL: &str = "fit";

/// The arguments of `hh4b fit-masses`.
#[derive(Args)]
pub struct FitMassesArgs {
    /// Input Parquet file with one list column of scores per event.
    input: PathBuf,
    /// Output Parquet file.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// The scores column.
    #[arg(long, default_value = "scores")]
    column: String,
    /// Worker threads (0 = one per core; the output is the same for any number).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// The job: read `column` from `input`, fit it, write the products to `file` in the output
/// directory.
fn job(input: &Path, column: &str, threads: usize, file: &str) -> Result<Config> {
    let doc = table([
        (
            "process",
            table([
                ("name", string("fit-masses")),
                ("threads", int(threads as u64)),
            ]),
        ),
        (
            "source",
            table([
                ("type", string("ParquetSource")),
                ("files", strings([input.to_string_lossy()])),
                ("columns", strings([column])),
            ]),
        ),
        (
            "modules",
            table([
                (
                    LABEL,
                    table([("type", string("MassFit")), ("scores", string(column))]),
                ),
                (
                    "write",
                    table([
                        ("type", string("ParquetOutput")),
                        ("file", string(file)),
                        ("columns", strings(PRODUCTS.map(|p| format!("{LABEL}.{p}")))),
                        ("strip_prefix", string(format!("{LABEL}."))),
                    ]),
                ),
            ]),
        ),
        ("paths", table([("fit", strings([LABEL]))])),
        ("endpaths", table([("write", strings(["write"]))])),
    ]);
    Ok(Config::from_table(document(doc))?)
}

/// `hh4b fit-masses ...`: fits every row and writes [`PRODUCTS`] per row to the output, which
/// appears only once complete; prints the rows and their statuses.
pub fn execute(a: FitMassesArgs) -> Result<()> {
    let (dir, name) = output_place(&a.output)?;
    let job = Job::build(
        job(&a.input, &a.column, a.threads, &name)?,
        &hh4b_modules::registry(),
        dir,
    )?;
    let options = RunOptions {
        progress: true,
        no_report_files: true,
        ..Default::default()
    };
    let ran = run(job, &options)?;
    let statuses: Vec<String> = count_statuses(&a.output)?
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    println!(
        "fitted {} rows ({}); wrote {}",
        ran.trig.events_read,
        statuses.join(", "),
        a.output.display()
    );
    Ok(())
}

/// Rows per value of the `status` column of the written file.
fn count_statuses(path: &Path) -> Result<BTreeMap<String, u64>> {
    let fail = || format!("{}", path.display());
    let file = std::fs::File::open(path).with_context(fail)?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).with_context(fail)?;
    let index = builder.schema().index_of("status").with_context(fail)?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [index]);
    let reader = builder.with_projection(mask).build().with_context(fail)?;
    let mut statuses = BTreeMap::new();
    for batch in reader {
        let batch = batch.with_context(fail)?;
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
    fn the_job_takes_any_path_as_it_is() {
        let config = job(
            Path::new("dir with \"quote\"/in.parquet"),
            "part.scores",
            2,
            "fit.parquet",
        )
        .unwrap();
        assert_eq!(config.process.name, "fit-masses");
        assert_eq!(
            config.source.params["files"],
            strings(["dir with \"quote\"/in.parquet"])
        );
    }

    #[test]
    fn a_missing_input_is_an_error_naming_it() {
        let out = std::env::temp_dir().join(format!("hh4b-fm-{}.parquet", std::process::id()));
        let args = FitMassesArgs {
            input: "no/such.parquet".into(),
            output: out.clone(),
            column: "scores".into(),
            threads: 1,
        };
        let err = format!("{:#}", execute(args).unwrap_err());
        assert!(err.contains("no/such.parquet"), "{err}");
        assert!(!out.exists());
    }
}
