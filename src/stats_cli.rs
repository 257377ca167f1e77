//! `hh4b stats ...`: the statistics of the paper's tables from the command line.
//!
//! The printed lines (`Z_A = <value>`, `kl_95cl = [lo, hi]`) are stable: scripts parse them.

use anyhow::{Result, bail};
use clap::Subcommand;
use hh4b_plot::{Axis, LineChart, Marker, Series, line_chart};
use hh4b_stats::{
    CountingLikelihood, NuisanceTreatment, Scan, ScanConfig, Scheme, SignalModel, YieldTable,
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
        /// PNG of −2Δln L against κλ: this scan and one per scheme of the yields file.
        #[arg(long)]
        plot: Option<PathBuf>,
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
            plot,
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
            let grid = ScanConfig {
                low,
                high,
                points,
                ..ScanConfig::default()
            };
            let scan = scan_scheme(&table, &scheme, &grid)?;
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
            if let Some(path) = plot {
                plot_scans(&path, &table, (&scheme, &scan), &grid)?;
                println!("wrote {}", path.display());
            }
        }
    }
    Ok(())
}

/// The κλ scan of one uncertainty scheme on the SM Asimov data set.
fn scan_scheme(table: &YieldTable, scheme: &Scheme, grid: &ScanConfig) -> Result<Scan> {
    let likelihood = CountingLikelihood::asimov_sm(
        SignalModel::from_table(table)?,
        table.background,
        scheme,
        NuisanceTreatment::default(),
    )?;
    Ok(scan_kl(&likelihood, grid)?)
}

/// Draws the requested scan and every scheme of the yields file (skipping a repeat of the
/// requested one) with the 95% CL line.
fn plot_scans(
    path: &std::path::Path,
    table: &YieldTable,
    requested: (&Scheme, &Scan),
    grid: &ScanConfig,
) -> Result<()> {
    let label = |s: &Scheme| {
        format!(
            "{} (σ_s {:.0}%, σ_b {:.0}%)",
            s.name,
            100.0 * s.signal,
            100.0 * s.background
        )
    };
    let curve = |s: &Scheme, scan: &Scan| Series {
        name: label(s),
        points: scan.points.iter().map(|p| (p.kl, p.delta)).collect(),
        band: Vec::new(),
    };
    let mut series = vec![curve(requested.0, requested.1)];
    for scheme in &table.scheme {
        let same =
            scheme.signal == requested.0.signal && scheme.background == requested.0.background;
        if !same {
            series.push(curve(scheme, &scan_scheme(table, scheme, grid)?));
        }
    }
    let chart = LineChart {
        title: "κλ scan on the SM Asimov data set".into(),
        x: Axis::linear("κλ").with_range(grid.low, grid.high),
        y: Axis::linear("−2Δln L").with_range(0.0, 10.0),
        series,
        markers: vec![Marker::Horizontal {
            y: grid.threshold,
            label: " 95% CL".into(),
        }],
    };
    Ok(line_chart(path, &[chart])?)
}
