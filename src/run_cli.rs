//! `hh4b run` and `hh4b validate`: a job, a workflow, or one shard of either; and what
//! every job run by the binary shares (warnings, the end-of-job summary, `[analysis]`).

use crate::{shard_cli, workflow_cli, yields_cli};
use anyhow::Result;
use clap::Args;
use hh4b_framework::anchors::{absolute, shown};
use hh4b_framework::executor::{RunOptions, RunSummary, run};
use hh4b_framework::shard::Shard;
use hh4b_framework::workflow::is_workflow;
use hh4b_framework::{Config, Job};
use hh4b_yields::queries::NamedResult;
use std::path::{Path, PathBuf};

/// The arguments of `hh4b run`.
#[derive(Args)]
pub struct RunArgs {
    /// The job config (TOML).
    config: PathBuf,
    /// The job's cores: threads for the framework and every module (overrides
    /// process.threads; 0 = the cores this process may use).
    #[arg(long)]
    threads: Option<usize>,
    /// Stop after this many events (overrides process.max_events).
    #[arg(long)]
    max_events: Option<u64>,
    /// Override any config value: -s modules.cut.min=400 (repeatable).
    #[arg(short = 's', long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
    /// Output directory (default out/<process name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar and no report tables (the JSON reports are still written).
    #[arg(long)]
    quiet: bool,
    /// Run only the I-th of N disjoint parts of the source's events, into
    /// <out>/shard-I-of-N; `hh4b merge` makes the N into what one run makes.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// The pass of a workflow that --shard runs (each pass is split on its own, after
    /// the one before is merged).
    #[arg(long, requires = "shard")]
    pass: Option<String>,
}

/// The arguments of `hh4b validate`.
#[derive(Args)]
pub struct ValidateArgs {
    /// The job config (TOML).
    config: PathBuf,
    /// Override any config value (repeatable).
    #[arg(short = 's', long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
}

/// `hh4b run ...`.
pub fn execute(a: RunArgs) -> Result<()> {
    let mut set = a.set;
    set.extend(a.threads.map(|t| format!("process.threads={t}")));
    set.extend(a.max_events.map(|m| format!("process.max_events={m}")));
    if let Some(shard) = a.shard {
        return shard_cli::run_shard(&a.config, a.out, &set, a.pass.as_deref(), shard, a.quiet);
    }
    if is_workflow(&a.config) {
        return workflow_cli::run(&a.config, a.out, &set, a.quiet);
    }
    let origin = a.config.display().to_string();
    let config = Config::load(&a.config, &set)?;
    // Made absolute once, here (docs/ARCHITECTURE.md, "Relative paths").
    let out = absolute(
        &a.out
            .unwrap_or_else(|| Path::new("out").join(&config.process.name)),
    );
    run_pass(config, &origin, &out, a.quiet).map(|_| ())
}

/// `hh4b validate ...`.
pub fn validate(a: ValidateArgs) -> Result<()> {
    if is_workflow(&a.config) {
        return workflow_cli::validate(&a.config, &a.set);
    }
    let config = Config::load(&a.config, &a.set)?;
    yields_cli::analysis_section(&config, &a.config.display().to_string())?;
    let job = Job::build(
        config,
        &hh4b_modules::registry(),
        absolute(Path::new("out")),
    )?;
    print_warnings(&job.warnings);
    println!("{}: OK", a.config.display());
    Ok(())
}

pub fn print_warnings(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// Runs one job config (`origin` names it in errors) into `out`, then its `[analysis]`.
pub fn run_pass(
    config: Config,
    origin: &str,
    out: &Path,
    quiet: bool,
) -> Result<(RunSummary, Vec<NamedResult>)> {
    let analysis = yields_cli::analysis_section(&config, origin)?;
    let threads = config.process.threads;
    let summary = run_job(config, out.to_path_buf(), quiet, false)?;
    let results = match analysis {
        Some(analysis) => {
            warn_skipped_files(&summary);
            yields_cli::run_analysis(&analysis, out, threads)?
        }
        None => Vec::new(),
    };
    Ok((summary, results))
}

pub fn run_job(config: Config, out: PathBuf, quiet: bool, one_off: bool) -> Result<RunSummary> {
    let job = Job::build(config, &hh4b_modules::registry(), out)?;
    print_warnings(&job.warnings);
    let summary = run(
        job,
        &RunOptions {
            progress: !quiet,
            no_report_files: one_off,
            ..Default::default()
        },
    )?;
    if !one_off {
        print_summary(&summary, quiet);
    }
    Ok(summary)
}

/// Yields normalised by a samples file's event counts are too low when input files were
/// skipped: the counts still include those files' events.
pub fn warn_skipped_files(summary: &RunSummary) {
    let skipped = &summary.trig.skipped_files;
    if !skipped.is_empty() {
        eprintln!(
            "warning: {} input file(s) were skipped (the TrigReport names them): a samples \
             file's n_gen or sum_weights still counts their events, so yields normalised by \
             it are low by their share",
            skipped.len()
        );
    }
}

/// The end of a job: its reports (a line when quiet) and the files it wrote.
pub fn print_summary(summary: &RunSummary, quiet: bool) {
    if quiet {
        println!(
            "{} events, {:.0} events/s",
            summary.trig.events_read, summary.time.events_per_second
        );
    } else {
        println!("{}", summary.trig.render());
        println!("{}", summary.time.render());
    }
    for f in &summary.files {
        println!("wrote {}", shown(f).display());
    }
}
