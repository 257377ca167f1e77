//! `hh4b`: the command line over the framework and modules crates.

use anyhow::Result;
use clap::{Parser, Subcommand};
use hh4b_framework::FrameworkError;
use std::process::ExitCode;

mod btag_wp_cli;
mod describe_cli;
mod fit_masses_cli;
mod generate_cli;
mod inspect_cli;
mod job_table;
mod model_bench_cli;
mod run_cli;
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
    Run(run_cli::RunArgs),
    /// Merges the shards of a job (or of a workflow's pass) into what one unsharded run
    /// would have written, refusing missing, duplicate, failed or mismatched shards.
    Merge(shard_cli::MergeArgs),
    /// Submits a job or workflow to a batch system in shards: `--slurm --shards N`; follow
    /// it with `--status DIR`, rerun what failed with `--resubmit DIR`.
    Submit(submit_cli::SubmitArgs),
    /// Checks a config without reading events: types, parameters, columns, paths, cycles.
    Validate(run_cli::ValidateArgs),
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
    Inspect(inspect_cli::InspectArgs),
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
        Command::Run(args) => run_cli::execute(args),
        Command::Validate(args) => run_cli::validate(args),
        Command::Submit(args) => submit_cli::execute(args),
        Command::Merge(args) => shard_cli::merge(args),
        Command::Describe { r#type } => describe_cli::describe(r#type.as_deref()),
        Command::Stats { command } => stats_cli::execute(command),
        Command::Inspect(args) => inspect_cli::execute(args),
        Command::BtagWp(args) => btag_wp_cli::execute(args),
        Command::ModelBench(args) => model_bench_cli::execute(args),
        Command::Yields(args) => yields_cli::yields(args),
        Command::WpScan(args) => yields_cli::wp_scan(args),
        Command::Roc(args) => yields_cli::roc(args),
        Command::Generate(args) => generate_cli::execute(args),
        Command::FitMasses(args) => fit_masses_cli::execute(args),
    }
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
