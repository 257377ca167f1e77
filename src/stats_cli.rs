//! `hh4b stats ...`: the statistics of the paper's tables from the command line.
//!
//! The printed lines (`Z_A = <value>`, `kl_95cl = [lo, hi]`) are stable: scripts parse them.

use anyhow::{Result, bail};
use clap::Subcommand;
use hh4b_stats::{
    CountingLikelihood, NuisanceTreatment, ScanConfig, Scheme, SignalModel, YieldTable,
    asimov_significance_rel, scan_kl,
};
use std::path::PathBuf;

/// The statistics subcommands.
#[derive(Subcommand)]
pub enum StatsCommand {
    /// Asimov significance Z_A with a relative background uncertainty.
    Significance {
        /// Expected signal events.
        #[arg(long)]
        signal: f64,
        /// Expected background events.
        #[arg(long)]
        background: f64,
        /// Relative background uncertainty σ_b/b (0 = none).
        #[arg(long, default_value_t = 0.0)]
        bkg_unc: f64,
    },
    /// Profile-likelihood scan of κλ on the SM Asimov data set; prints the 95% CL interval(s).
    KlScan {
        /// Yields file (see configs/paper_yields.toml).
        #[arg(long)]
        yields: PathBuf,
        /// Relative signal uncertainty (default: none, or the scheme's).
        #[arg(long)]
        sig_unc: Option<f64>,
        /// Relative background uncertainty (default: none, or the scheme's).
        #[arg(long)]
        bkg_unc: Option<f64>,
        /// Use an uncertainty scheme defined in the yields file (e.g. realistic).
        #[arg(long)]
        scheme: Option<String>,
        /// Lowest κλ scanned.
        #[arg(long, default_value_t = -5.0)]
        low: f64,
        /// Highest κλ scanned.
        #[arg(long, default_value_t = 15.0)]
        high: f64,
        /// Scan points.
        #[arg(long, default_value_t = 100)]
        points: usize,
    },
}

/// Runs a statistics subcommand.
pub fn execute(command: StatsCommand) -> Result<()> {
    match command {
        StatsCommand::Significance {
            signal,
            background,
            bkg_unc,
        } => {
            let z = asimov_significance_rel(signal, background, bkg_unc)?;
            println!("Z_A = {z:.4}");
        }
        StatsCommand::KlScan {
            yields,
            sig_unc,
            bkg_unc,
            scheme,
            low,
            high,
            points,
        } => {
            let table = YieldTable::from_path(&yields)?;
            let base = match &scheme {
                Some(name) => match table.scheme(name) {
                    Some(s) => s.clone(),
                    None => {
                        let known: Vec<&str> =
                            table.scheme.iter().map(|s| s.name.as_str()).collect();
                        bail!(
                            "{}: no scheme '{name}' (known: {})",
                            yields.display(),
                            known.join(", ")
                        )
                    }
                },
                None => Scheme {
                    name: "custom".into(),
                    signal: 0.0,
                    background: 0.0,
                },
            };
            let scheme = Scheme {
                name: base.name,
                signal: sig_unc.unwrap_or(base.signal),
                background: bkg_unc.unwrap_or(base.background),
            };
            let model = SignalModel::from_table(&table)?;
            let likelihood = CountingLikelihood::asimov_sm(
                model,
                table.background,
                &scheme,
                NuisanceTreatment::default(),
            )?;
            let scan = scan_kl(
                &likelihood,
                &ScanConfig {
                    low,
                    high,
                    points,
                    ..ScanConfig::default()
                },
            )?;
            let brackets: Vec<String> = scan
                .intervals
                .iter()
                .map(|i| {
                    let lo = if i.low_open {
                        format!("<{:.3}", i.low)
                    } else {
                        format!("{:.3}", i.low)
                    };
                    let hi = if i.high_open {
                        format!(">{:.3}", i.high)
                    } else {
                        format!("{:.3}", i.high)
                    };
                    format!("[{lo}, {hi}]")
                })
                .collect();
            println!(
                "# signal unc {:.3}, background unc {:.3}, {} points over [{low}, {high}]",
                scheme.signal, scheme.background, points
            );
            println!("kl_95cl = {}", brackets.join(" "));
        }
    }
    Ok(())
}
