//! `hh4b generate`: toy events of one process to a Parquet file, through a one-off job
//! (ToySource → ParquetOutput).

use crate::job_table::{document, int, output_place, string, strings, table};
use anyhow::Result;
use clap::Args;
use hh4b_framework::Config;
use hh4b_framework::anchors::absolute;
use std::path::PathBuf;

/// The arguments of `hh4b generate`.
#[derive(Args)]
pub struct GenerateArgs {
    /// hh4b, h1h2, zz4b, zh4b, qcd or ttbar.
    #[arg(long)]
    process: String,
    /// Number of events.
    #[arg(short = 'n', long)]
    events: u64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output Parquet file.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Threads generating events (the file is the same for any number).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// The job that writes `events` toy events of `process` to `file` in its output directory.
fn job(a: &GenerateArgs, file: &str) -> Result<Config> {
    let doc = table([
        (
            "process",
            table([
                ("name", string("generate")),
                ("threads", int(a.threads as u64)),
            ]),
        ),
        (
            "source",
            table([
                ("type", string("ToySource")),
                ("process", string(a.process.as_str())),
                ("events", int(a.events)),
                ("seed", int(a.seed)),
            ]),
        ),
        (
            "modules",
            table([(
                "write",
                table([("type", string("ParquetOutput")), ("file", string(file))]),
            )]),
        ),
        ("endpaths", table([("write", strings(["write"]))])),
    ]);
    Ok(Config::from_table(document(doc))?)
}

/// `hh4b generate ...`.
pub fn execute(a: GenerateArgs) -> Result<()> {
    let (dir, file) = output_place(&a.output)?;
    crate::run_cli::run_job(job(&a, &file)?, absolute(&dir), true, true)?;
    println!(
        "wrote {} {} events to {}",
        a.events,
        a.process,
        a.output.display()
    );
    Ok(())
}
