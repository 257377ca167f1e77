//! `hh4b btag-wp`: runs the built-in working-point job (configs/btag_wp.toml) and prints its
//! table of B thresholds, b efficiencies and non-b mistag rates.

use anyhow::{Context, Result};
use clap::Args;
use hh4b_framework::Config;
use hh4b_framework::config::apply_override;
use std::path::{Path, PathBuf};

/// The job, built into the binary so that the command runs from any directory.
const CONFIG: &str = include_str!("../configs/btag_wp.toml");

/// `hh4b btag-wp`.
#[derive(Args)]
pub struct BtagWpArgs {
    /// Toy events to tag (default 2000).
    #[arg(long)]
    events: Option<u64>,
    /// Toy process (default ttbar).
    #[arg(long)]
    process: Option<String>,
    /// The SophonAK4 ONNX model (default ../shared/models/sophonak4.onnx).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Worker threads (0 = one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Target mistag rates, comma-separated (default 0.1,0.01,0.001).
    #[arg(long, value_delimiter = ',')]
    mistag: Vec<f64>,
    /// Override any value of the built-in config: -s modules.ak4.radius=0.5 (repeatable).
    #[arg(short = 's', long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
    /// Output directory (default out/btag_wp).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs the job and prints the table.
pub fn execute(args: BtagWpArgs) -> Result<()> {
    let mut doc: toml::Table = toml::from_str(CONFIG).context("the built-in btag_wp config")?;
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut set: Vec<String> = Vec::new();
    set.extend(args.events.map(|n| format!("source.events={n}")));
    set.extend(
        args.process
            .map(|p| format!("source.process={}", quote(&p))),
    );
    set.extend(
        args.model
            .map(|m| format!("modules.sophon.model={}", quote(&m.display().to_string()))),
    );
    set.extend(args.threads.map(|t| format!("process.threads={t}")));
    if !args.mistag.is_empty() {
        let rates: Vec<String> = args.mistag.iter().map(f64::to_string).collect();
        set.push(format!(
            "modules.btag_wp.mistag_rates=[{}]",
            rates.join(", ")
        ));
    }
    set.extend(args.set);
    for o in &set {
        apply_override(&mut doc, o).map_err(|m| anyhow::anyhow!("-s {o}: {m}"))?;
    }
    let mut config = Config::from_table(doc)?;
    // The built-in config is configs/btag_wp.toml of the repository the binary was built
    // from: its paths are relative to that file, the command line's to the working directory.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/btag_wp.toml");
    config.anchors =
        hh4b_framework::anchors::Anchors::of_file(&file, set.iter().map(String::as_str));
    let out = hh4b_framework::anchors::absolute(
        &args
            .out
            .unwrap_or_else(|| Path::new("out").join(&config.process.name)),
    );
    crate::run_cli::run_job(config, out.clone(), true, false)?;
    let table = out.join("btag_wp.txt");
    let text = std::fs::read_to_string(&table)
        .with_context(|| format!("cannot read {}", table.display()))?;
    print!("{text}");
    Ok(())
}
