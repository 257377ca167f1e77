//! `hh4b stats ...`: the statistics of the paper's tables from the command line.
//!
//! The printed lines (`Z_A = <value>`, `kl_95cl = [lo, hi]`) are stable: scripts parse them.

use anyhow::{Result, bail};
use clap::Subcommand;
use hh4b_framework::anchors::absolute;
use hh4b_framework::report::Table;
use hh4b_plot::{Axis, LineChart, Marker, Series, line_chart};
use hh4b_stats::uncertainty::{
    CountedIn, DEFAULT_ZZ_START, FittedShape, QCD_PARAMETERS, UncertaintyStudy, ZZ_PARAMETERS,
    fit_qcd_shape, fit_zz_shape,
};
use hh4b_stats::{
    CountingLikelihood, Interval, NuisanceTreatment, Scan, ScanConfig, Scheme, SignalModel,
    YieldTable, asimov_significance_rel, scan_kl,
};
use hh4b_yields::{Catalog, SampleSet, mass_points};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// Where `hh4b run configs/jetfree.toml` writes the pass whose ntuples a study with
/// `[ntuple]` reads (`{out}` of its samples file).
const DEFAULT_STUDY_OUT: &str = "out/jetfree/correct";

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
        /// Take the signal and background uncertainties from this uncertainty study (as
        /// `hh4b stats uncertainty` computes them) unless --sig-unc / --bkg-unc are given.
        #[arg(long, conflicts_with = "scheme")]
        study: Option<PathBuf>,
        /// Number of toys of the --study (default: the study file's).
        #[arg(long, requires = "study")]
        toys: Option<usize>,
        /// The job output directory a study with [ntuple] reads (`{out}` of its samples file).
        #[arg(long, default_value = DEFAULT_STUDY_OUT)]
        out: PathBuf,
    },
    /// The ZZ-based uncertainty study: toys of ZZ + QCD on the mass plane, one yield fit per
    /// toy; prints the relative spreads of the ZZ and QCD yields (docs/STATISTICS.md).
    Uncertainty(UncertaintyArgs),
}

/// Arguments of `hh4b stats uncertainty`.
#[derive(clap::Args)]
pub struct UncertaintyArgs {
    /// The study file (see configs/uncertainty_paper.toml).
    #[arg(long)]
    study: PathBuf,
    /// Number of toys (default: the file's).
    #[arg(long)]
    toys: Option<usize>,
    /// Seed of the toys (default: the file's).
    #[arg(long)]
    seed: Option<u64>,
    /// The job output directory a study with [ntuple] reads (`{out}` of its samples file).
    #[arg(long, default_value = DEFAULT_STUDY_OUT)]
    out: PathBuf,
    /// Threads for the toys (0 = the cores this process may use); the result is the same for
    /// any number.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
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
            study,
            toys,
            out,
        } => {
            let table = YieldTable::from_path(&yields)?;
            let (sig_unc, bkg_unc) = match &study {
                Some(path) => {
                    let (s, b) = study_uncertainties(path, &out, toys)?;
                    (sig_unc.or(Some(s)), bkg_unc.or(Some(b)))
                }
                None => (sig_unc, bkg_unc),
            };
            let base = base_scheme(&table, scheme.as_deref(), &yields)?;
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
            let brackets: Vec<String> = scan.intervals.iter().map(interval_text).collect();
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
        StatsCommand::Uncertainty(args) => uncertainty(&args)?,
    }
    Ok(())
}

/// The yields file's scheme `name`, or with none named a "custom" one of no uncertainties
/// (the command line's own then set them).
fn base_scheme(table: &YieldTable, name: Option<&str>, yields: &Path) -> Result<Scheme> {
    let Some(name) = name else {
        return Ok(Scheme {
            name: "custom".into(),
            signal: 0.0,
            background: 0.0,
        });
    };
    match table.scheme(name) {
        Some(s) => Ok(s.clone()),
        None => {
            let known: Vec<&str> = table.scheme.iter().map(|s| s.name.as_str()).collect();
            bail!(
                "{}: no scheme '{name}' (known: {})",
                yields.display(),
                known.join(", ")
            )
        }
    }
}

/// `[low, high]` to three decimals, an end beyond the scan range marked `<` or `>`.
fn interval_text(i: &Interval) -> String {
    let lo = if i.low_open { "<" } else { "" };
    let hi = if i.high_open { ">" } else { "" };
    format!("[{lo}{:.3}, {hi}{:.3}]", i.low, i.high)
}

/// The study of `path` run quietly with its own seed and `toys` toys (default: its own
/// count): (signal, background) relative uncertainties for the κλ scan.
fn study_uncertainties(path: &Path, out: &Path, toys: Option<usize>) -> Result<(f64, f64)> {
    let study = ready_study(path, out)?;
    let prepared = study.prepare(&path.display().to_string())?;
    let count = toys.unwrap_or(study.toys.count);
    let r = prepared.run(count, study.toys.seed, &|| {})?;
    println!(
        "# uncertainties from {}: ZZ {:.4}, QCD {:.4} ({} toys)",
        path.display(),
        r.zz_in_window.relative(),
        r.qcd_in_window.relative(),
        r.toys
    );
    Ok((r.zz_in_window.relative(), r.qcd_in_window.relative()))
}

/// `hh4b stats uncertainty`: the toys with a progress bar, then the spreads and pulls.
fn uncertainty(args: &UncertaintyArgs) -> Result<()> {
    let origin = args.study.display().to_string();
    let study = ready_study(&args.study, &args.out)?;
    let prepared = study.prepare(&origin)?;
    let count = args.toys.unwrap_or(study.toys.count);
    let seed = args.seed.unwrap_or(study.toys.seed);
    let threads = match args.threads {
        0 => hh4b_framework::executor::available_cores(),
        n => n,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let bar = match args.quiet {
        true => ProgressBar::hidden(),
        false => ProgressBar::new(count as u64).with_style(ProgressStyle::with_template(
            "{bar:40} {pos}/{len} toys, {per_sec}, eta {eta}",
        )?),
    };
    let r = pool.install(|| prepared.run(count, seed, &|| bar.inc(1)))?;
    bar.finish_and_clear();
    let [fit_zz, fit_qcd] = r.expected_in_fit;
    let [win_zz, win_qcd] = r.expected_in_windows;
    println!(
        "# {origin}: {} toys fitted, {} failed, seed {seed}",
        r.toys, r.failed
    );
    println!("# expected in the fit region: ZZ {fit_zz:.2}, QCD {fit_qcd:.2}");
    println!("# expected in the windows: ZZ {win_zz:.2} (ZZ window), QCD {win_qcd:.2} (HH window)");
    let mut t = Table::new(&["quantity", "mean", "std", "relative", "paper"]);
    for (name, spread, paper) in [
        ("ZZ yield in the ZZ window", r.zz_in_window, "18.8%"),
        ("QCD yield in the HH window", r.qcd_in_window, "6.4%"),
    ] {
        t.row(vec![
            name.into(),
            format!("{:.3}", spread.mean),
            format!("{:.3}", spread.std),
            format!("{:.2}%", 100.0 * spread.relative()),
            paper.into(),
        ]);
    }
    for (name, pull) in [
        ("pull of the ZZ yield", r.zz_pull),
        ("pull of the QCD yield", r.qcd_pull),
    ] {
        t.row(vec![
            name.into(),
            format!("{:.3}", pull.mean),
            format!("{:.3}", pull.std),
            String::new(),
            String::new(),
        ]);
    }
    print!("{}", t.render());
    println!("sig_unc = {:.4}", r.zz_in_window.relative());
    println!("bkg_unc = {:.4}", r.qcd_in_window.relative());
    Ok(())
}

/// The study of `path`, with its yields and shapes fitted to the ntuples of the job in `out`
/// first if it has an `[ntuple]` section (the fitted parameters are printed).
fn ready_study(path: &Path, out: &Path) -> Result<UncertaintyStudy> {
    let study = UncertaintyStudy::from_path(path)?;
    let Some(n) = &study.ntuple else {
        return Ok(study);
    };
    let mut catalog = Catalog::new(0)?;
    catalog.register_samples(&SampleSet::from_path(&n.samples)?.in_job(&absolute(out)))?;
    let origin = path.display();
    let zz_name = format!("{origin} [ntuple] zz ({})", n.zz);
    let qcd_name = format!("{origin} [ntuple] qcd ({})", n.qcd);
    let zz_points = mass_points(&catalog, &zz_name, &n.zz, &n.m1, &n.m2)?;
    let qcd_points = mass_points(&catalog, &qcd_name, &n.qcd, &n.m1, &n.m2)?;
    let start = study.zz_shape.unwrap_or(DEFAULT_ZZ_START);
    let zz = fit_zz_shape(&zz_points, &study.region, &start, &zz_name)?;
    let qcd = fit_qcd_shape(&qcd_points, &study.region, &qcd_name)?;
    println!("# shapes fitted to the events of {}:", shown_dir(out));
    let mut t = Table::new(&["shape", "parameter", "value", "error"]);
    fitted_rows(&mut t, "ZZ", &zz, &ZZ_PARAMETERS);
    fitted_rows(&mut t, "QCD", &qcd, &QCD_PARAMETERS);
    print!("{}", t.render());
    for (name, events, selected) in [
        ("ZZ", zz.events, zz.yield_in_square),
        ("QCD", qcd.events, qcd.yield_in_square),
    ] {
        println!("# {name}: {events} events in the fit region; Σw in the square {selected:.3}");
    }
    let fitted = study.with_fitted(&zz, &qcd);
    let yields = fitted.yields.expect("with_fitted sets the yields");
    let from = match study.yields {
        Some(_) => "the study's [yields]",
        None => "the selected events",
    };
    let within = match yields.counted_in {
        CountedIn::Square => "the square",
        CountedIn::Fit => "the fit region",
    };
    println!(
        "# yields in {within} from {from}: ZZ {:.3}, QCD {:.3}",
        yields.zz, yields.qcd
    );
    Ok(fitted)
}

fn shown_dir(out: &Path) -> String {
    hh4b_framework::anchors::shown(&absolute(out))
        .display()
        .to_string()
}

fn fitted_rows<S, const D: usize>(
    t: &mut Table,
    shape: &str,
    fit: &FittedShape<S, D>,
    names: &[&str; D],
) {
    for i in 0..D {
        t.row(vec![
            shape.into(),
            names[i].into(),
            format!("{:.5}", fit.parameters[i]),
            format!("{:.5}", fit.errors[i]),
        ]);
    }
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
