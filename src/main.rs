//! `hh4b`: the command line over the framework and modules crates.

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use hh4b_framework::anchors::{absolute, shown};
use hh4b_framework::config::framework_keys;
use hh4b_framework::executor::{RunOptions, RunSummary, run};
use hh4b_framework::report::Table;
use hh4b_framework::shard::Shard;
use hh4b_framework::workflow::is_workflow;
use hh4b_framework::{Config, FrameworkError, Job};
use hh4b_yields::queries::NamedResult;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod btag_wp_cli;
mod fit_masses_cli;
mod generate_cli;
mod inspect_cli;
mod job_table;
mod model_bench_cli;
mod shard_cli;
mod stats_cli;
mod submit_cli;
mod workflow_cli;
mod workflow_report;
mod yields_cli;

/// Streaming event processing for the jet-free HH→4b analysis.
#[derive(Parser)]
#[command(name = "hh4b", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a job config: source → paths → end paths, then prints the TrigReport and TimeReport.
    Run {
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
    },
    /// Merges the shards of a job (or of a workflow's pass) into what one unsharded run
    /// would have written, refusing missing, duplicate, failed or mismatched shards.
    Merge {
        /// The job's (or pass's) output directory: where the merged outputs go.
        out: PathBuf,
        /// Shard directories (default: every shard-I-of-N in OUT).
        shards: Vec<PathBuf>,
        /// No report tables.
        #[arg(long)]
        quiet: bool,
    },
    /// Submits a job or workflow to a batch system in shards: `--slurm --shards N`; follow
    /// it with `--status DIR`, rerun what failed with `--resubmit DIR`.
    Submit(submit_cli::SubmitArgs),
    /// Checks a config without reading events: types, parameters, columns, paths, cycles.
    Validate {
        /// The job config (TOML).
        config: PathBuf,
        /// Override any config value (repeatable).
        #[arg(short = 's', long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
    },
    /// Lists module types; with TYPE, its parameters with type, default and doc.
    Describe {
        /// A module type name.
        r#type: Option<String>,
    },
    /// SQL over ntuples (DataFusion): inline, from a file, or a named query of a config.
    Yields(yields_cli::YieldsArgs),
    /// Scans a discriminant threshold: yields per process, s, b, Z_A, the optimum, a PNG.
    WpScan(yields_cli::WpScanArgs),
    /// ROC curves scaled to yields for several strategies on one PNG, with Poisson bands.
    Roc(yields_cli::RocArgs),
    /// b-tag working points: B thresholds for target non-b mistag rates on toy jets with
    /// hadron-flavour truth, as a table and a ROC PNG.
    BtagWp(btag_wp_cli::BtagWpArgs),
    /// Times an ONNX model on synthetic inputs (same loader and runner as the modules);
    /// prints `ms_per_item = <value>`.
    ModelBench(model_bench_cli::ModelBenchArgs),
    /// Lists the columns, types and entries of a ROOT or Parquet file, then its first events.
    Inspect {
        /// A ROOT or Parquet file.
        file: PathBuf,
        /// Events to show.
        #[arg(short = 'n', long, default_value_t = 3)]
        events: usize,
        /// The TTree of a ROOT file.
        #[arg(long, default_value = "tree")]
        tree: String,
    },
    /// Statistics: Asimov significance and the κλ scan of the paper's tables.
    Stats {
        #[command(subcommand)]
        command: stats_cli::StatsCommand,
    },
    /// Writes toy events of one process to a Parquet file.
    Generate(generate_cli::GenerateArgs),
    /// Fits (m1, m2) per row of a Parquet file of classifier scores (136 or 138 per row):
    /// writes m1, m2, status, chi2, maxbin_m1, maxbin_m2.
    FitMasses(fit_masses_cli::FitMassesArgs),
}

fn main() -> ExitCode {
    match execute(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            match e.downcast_ref::<FrameworkError>() {
                Some(FrameworkError::Config(errors)) if errors.len() > 1 => {
                    eprintln!("error: the config has {} problem(s):", errors.len());
                    for err in errors {
                        eprintln!("  - {err}");
                    }
                }
                _ => eprintln!("error: {e:#}"),
            }
            ExitCode::FAILURE
        }
    }
}

fn execute(command: Command) -> Result<()> {
    match command {
        Command::Run {
            config,
            threads,
            max_events,
            mut set,
            out,
            quiet,
            shard,
            pass,
        } => {
            set.extend(threads.map(|t| format!("process.threads={t}")));
            set.extend(max_events.map(|m| format!("process.max_events={m}")));
            if let Some(shard) = shard {
                return shard_cli::run_shard(&config, out, &set, pass.as_deref(), shard, quiet);
            }
            if is_workflow(&config) {
                return workflow_cli::run(&config, out, &set, quiet);
            }
            let origin = config.display().to_string();
            let config = Config::load(&config, &set)?;
            // Made absolute once, here (docs/ARCHITECTURE.md, "Relative paths").
            let out = absolute(&out.unwrap_or_else(|| Path::new("out").join(&config.process.name)));
            run_pass(config, &origin, &out, quiet).map(|_| ())
        }
        Command::Validate { config: path, set } if is_workflow(&path) => {
            workflow_cli::validate(&path, &set)
        }
        Command::Validate { config: path, set } => {
            let config = Config::load(&path, &set)?;
            yields_cli::analysis_section(&config, &path.display().to_string())?;
            let job = Job::build(
                config,
                &hh4b_modules::registry(),
                absolute(Path::new("out")),
            )?;
            print_warnings(&job.warnings);
            println!("{}: OK", path.display());
            Ok(())
        }
        Command::Submit(args) => submit_cli::execute(args),
        Command::Merge { out, shards, quiet } => shard_cli::merge_shards(&out, shards, quiet),
        Command::Describe { r#type } => describe(r#type.as_deref()),
        Command::Stats { command } => stats_cli::execute(command),
        Command::Inspect { file, events, tree } => inspect_cli::inspect(&file, &tree, events),
        Command::BtagWp(args) => btag_wp_cli::execute(args),
        Command::ModelBench(args) => model_bench_cli::execute(args),
        Command::Yields(args) => yields_cli::yields(args),
        Command::WpScan(args) => yields_cli::wp_scan(args),
        Command::Roc(args) => yields_cli::roc(args),
        Command::Generate(args) => generate_cli::execute(args),
        Command::FitMasses(args) => fit_masses_cli::execute(args),
    }
}

fn print_warnings(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// Runs one job config (`origin` names it in errors) into `out`, then its `[analysis]`.
fn run_pass(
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

fn run_job(config: Config, out: PathBuf, quiet: bool, one_off: bool) -> Result<RunSummary> {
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
fn warn_skipped_files(summary: &RunSummary) {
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
fn print_summary(summary: &RunSummary, quiet: bool) {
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

fn describe(name: Option<&str>) -> Result<()> {
    let registry = hh4b_modules::registry();
    let Some(name) = name else {
        let mut t = Table::new(&["type", "kind", "what it does"]);
        for m in registry.types() {
            t.row(vec![
                m.name.to_string(),
                m.kind.to_string(),
                m.summary.to_string(),
            ]);
        }
        print!("{}", t.render());
        return Ok(());
    };
    let Some(m) = registry.get(name) else {
        bail!("{}", registry.unknown_type_message(name))
    };
    println!("{} ({}): {}\n", m.name, m.kind, m.summary);
    let mut t = Table::new(&["parameter", "type", "default", "doc"]);
    for p in m.params().into_iter().chain(framework_keys(m.kind)) {
        let default = if p.required {
            "(required)".to_string()
        } else {
            p.default.unwrap_or_else(|| "none".into())
        };
        t.row(vec![p.name, p.type_desc, default, p.doc]);
    }
    print!("{}", t.render());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::ModuleError;

    #[test]
    fn a_module_error_is_printed_once() {
        let e = anyhow::Error::new(FrameworkError::Module {
            label: "ak4".into(),
            type_name: "AntiKt".into(),
            event: Some(hh4b_framework::error::EventPlace::number(7)),
            error: ModuleError::event(0, "entry 3 of part_px is NaN"),
        });
        assert_eq!(
            format!("{e:#}"),
            "module 'ak4' (AntiKt), event 7: entry 3 of part_px is NaN"
        );
        let wrapped = anyhow::anyhow!("disk full").context("writing out/skim.parquet");
        assert_eq!(
            format!("{wrapped:#}"),
            "writing out/skim.parquet: disk full"
        );
    }
}
