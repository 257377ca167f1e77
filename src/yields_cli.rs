//! `hh4b yields`, `hh4b wp-scan`, `hh4b roc`: SQL over the ntuples a job wrote.

use anyhow::{Context, Result, bail};
use clap::Args;
use hh4b_framework::Config;
use hh4b_framework::anchors::{Anchors, absolute, shown};
use hh4b_yields::queries::NamedResult;
use hh4b_yields::{
    AnalysisQueries, Catalog, Format, LooseWindow, SampleSet, ScanRequest, Strategy,
    default_thresholds, plot_roc, plot_scan, render, roc_curves, scan,
};
use std::path::{Path, PathBuf};

/// Where the tables come from: ntuple files as table `events`, and/or a samples file.
#[derive(Args)]
pub struct Inputs {
    /// Ntuple Parquet files, directories or globs, registered as one table (see --table).
    inputs: Vec<String>,
    /// Name of the table the positional inputs form.
    #[arg(long, default_value = "events")]
    table: String,
    /// Samples file: one table per sample, the `events` view with process, is_signal and
    /// weight = σ·BR·L/N_gen, and the `samples` table.
    #[arg(long)]
    samples: Option<PathBuf>,
    /// Query threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

impl Inputs {
    /// The catalog of the inputs; `config_has_tables`: an analysis config registers its own
    /// samples and tables afterwards, so no input here is fine.
    fn catalog(&self, config_has_tables: bool) -> Result<(Catalog, Option<SampleSet>)> {
        if self.inputs.is_empty() && self.samples.is_none() && !config_has_tables {
            bail!(
                "nothing to query: give ntuple files, --samples FILE or --config CFG --query NAME"
            );
        }
        let mut catalog = Catalog::new(self.threads)?;
        let set = match &self.samples {
            Some(path) => {
                let set = SampleSet::from_path(path)?;
                catalog.register_samples(&set)?;
                Some(set)
            }
            None => None,
        };
        if !self.inputs.is_empty() {
            if set.is_some() && self.table == "events" {
                bail!("--samples defines the events view; name the files' table with --table");
            }
            catalog.register_files(&self.table, &self.inputs)?;
        }
        Ok((catalog, set))
    }
}

/// `hh4b yields`.
#[derive(Args)]
pub struct YieldsArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// The query.
    #[arg(long, conflicts_with_all = ["sql_file", "query"])]
    sql: Option<String>,
    /// A file holding the query.
    #[arg(long)]
    sql_file: Option<PathBuf>,
    /// A named query of an analysis config's [analysis.queries], or one of its ROC plots
    /// (`roc`, `roc_<name>`: the plot is redrawn in the job's output directory and the
    /// backgrounds at matched signal yields printed), with --config.
    #[arg(long, requires = "config", conflicts_with = "sql_file")]
    query: Option<String>,
    /// The analysis config holding --query (its samples and tables are registered too).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The output directory of the job --config ran as (`{out}`): by default `out/<its
    /// process name>`; a workflow's pass is under the workflow's, e.g. out/jetfree/correct.
    #[arg(long, requires = "config")]
    out: Option<PathBuf>,
    /// table, csv, markdown or json.
    #[arg(long, default_value = "table")]
    format: Format,
    /// Write the result here instead of printing it.
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
}

/// `hh4b wp-scan`.
#[derive(Args)]
pub struct WpScanArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// The discriminant (a column or SQL expression).
    #[arg(long)]
    score: String,
    /// The signal region (SQL condition).
    #[arg(long, default_value = hh4b_yields::working_point::DEFAULT_REGION)]
    region: String,
    /// Further selection of every event (SQL condition), e.g. a trigger path column.
    #[arg(long = "where")]
    selection: Option<String>,
    /// The table scanned (needs process, is_signal, weight).
    #[arg(long = "from", default_value = "events")]
    from: String,
    /// Relative background uncertainty in Z_A.
    #[arg(long, default_value_t = 0.0)]
    bkg_unc: f64,
    /// Lowest background allowed at the optimum.
    #[arg(long, default_value_t = 0.0)]
    min_background: f64,
    /// Thresholds (comma-separated); default 0–0.9 by 0.05 then 1 − 10⁻ˣ, x = 1…6 by 0.05.
    #[arg(long, value_delimiter = ',')]
    thresholds: Vec<f64>,
    /// The paper's QCD trick: count this process in --loose-window, scaled into the region.
    #[arg(long, requires = "loose_window")]
    loose_process: Option<String>,
    /// The looser window (SQL condition), e.g. in_circle(m1, m2, 125, 125, 45).
    #[arg(long, requires = "loose_process")]
    loose_window: Option<String>,
    /// PNG of yields and Z_A against the threshold.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// table, csv, markdown or json.
    #[arg(long, default_value = "table")]
    format: Format,
}

/// `hh4b roc`.
#[derive(Args)]
pub struct RocArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// A strategy NAME=SQL, the query giving score, weight, is_signal per event (repeatable).
    #[arg(long = "strategy", required = true)]
    strategies: Vec<Strategy>,
    /// The PNG.
    #[arg(long)]
    plot: PathBuf,
}

/// Runs `hh4b yields`.
pub fn yields(args: YieldsArgs) -> Result<()> {
    let (mut catalog, _) = args.inputs.catalog(args.query.is_some())?;
    let (name, sql) = match (&args.sql, &args.sql_file, &args.query) {
        (Some(sql), _, _) => ("--sql".to_string(), sql.clone()),
        (_, Some(file), _) => (
            file.display().to_string(),
            std::fs::read_to_string(file)
                .with_context(|| format!("cannot read {}", file.display()))?,
        ),
        (_, _, Some(query)) => {
            let Some(path) = args.config.as_deref() else {
                bail!("--query needs --config");
            };
            let job = AnalysisOfConfig::register(&mut catalog, path, args.out.as_deref())?;
            if let Some((_, step)) = job.analysis.rocs.iter().find(|(n, _)| n == query) {
                let (summary, result, plot) =
                    step.run(&catalog, &job.out_dir, job.luminosity_fb)?;
                let text = format!("{summary}\n\n{}", render(&result, args.format)?);
                emit(&text, args.output.as_deref())?;
                // Beside the table, not in it: stdout may be read as CSV.
                eprintln!("wrote {}", shown(&plot).display());
                return Ok(());
            }
            let (name, sql) = job.query(query)?;
            let result = catalog.sql(&name, &sql)?;
            emit(&render(&result, args.format)?, args.output.as_deref())?;
            if let Some(plot) = job.analysis.plots.iter().find(|p| p.query == *query) {
                let path = plot.draw(&result, &job.out_dir)?;
                eprintln!("wrote {}", shown(&path).display());
            }
            return Ok(());
        }
        _ => bail!("give the query: --sql, --sql-file or --query with --config"),
    };
    let text = render(&catalog.sql(&name, &sql)?, args.format)?;
    emit(&text, args.output.as_deref())
}

/// An analysis config's `[analysis]` section, its samples and tables registered with `{out}`
/// = the job's default output directory.
struct AnalysisOfConfig {
    file: PathBuf,
    analysis: AnalysisQueries,
    out_dir: PathBuf,
    luminosity_fb: Option<f64>,
}

impl AnalysisOfConfig {
    fn register(
        catalog: &mut Catalog,
        path: &Path,
        out: Option<&Path>,
    ) -> Result<AnalysisOfConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let doc: toml::Table = toml::from_str(&text)
            .with_context(|| format!("{} is not valid TOML", path.display()))?;
        let Some(toml::Value::Table(section)) = doc.get("analysis") else {
            bail!("{}: no [analysis] section", path.display());
        };
        let analysis = AnalysisQueries::from_table(section, &Anchors::of_file(path, []))
            .map_err(|e| anyhow::anyhow!("{} [analysis]: {}", path.display(), e.join("; ")))?;
        let name = doc
            .get("process")
            .and_then(|p| p.get("name"))
            .and_then(|n| n.as_str())
            .unwrap_or_default();
        let out_dir = absolute(&out.map_or_else(|| Path::new("out").join(name), Path::to_path_buf));
        let out = out_dir.display().to_string();
        let mut luminosity_fb = None;
        if let Some(samples) = &analysis.samples {
            let set = SampleSet::from_path(samples)?.in_job(&out_dir);
            luminosity_fb = Some(set.luminosity_fb);
            catalog.register_samples(&set)?;
        }
        for (table, pattern) in &analysis.tables {
            catalog.register_files(table, &[pattern.replace("{out}", &out)])?;
        }
        Ok(AnalysisOfConfig {
            file: path.to_path_buf(),
            analysis,
            out_dir,
            luminosity_fb,
        })
    }

    /// The named query: its name and SQL.
    fn query(&self, query: &str) -> Result<(String, String)> {
        let queries = &self.analysis.queries;
        let Some((_, sql)) = queries.iter().find(|(n, _)| n == query) else {
            let known: Vec<&str> = queries
                .iter()
                .map(|(n, _)| n.as_str())
                .chain(self.analysis.rocs.iter().map(|(n, _)| n.as_str()))
                .collect();
            bail!(
                "{}: no query '{query}' (known: {})",
                self.file.display(),
                known.join(", ")
            );
        };
        Ok((query.to_string(), sql.clone()))
    }
}

/// Runs `hh4b wp-scan`.
pub fn wp_scan(args: WpScanArgs) -> Result<()> {
    let (catalog, _) = args.inputs.catalog(false)?;
    let request = ScanRequest {
        table: args.from,
        score: args.score,
        region: args.region,
        selection: args.selection,
        thresholds: if args.thresholds.is_empty() {
            default_thresholds()
        } else {
            args.thresholds
        },
        rel_unc_background: args.bkg_unc,
        min_background: args.min_background,
        loose: args
            .loose_process
            .zip(args.loose_window)
            .map(|(process, window)| LooseWindow { process, window }),
    };
    let result = scan(&catalog, &request)?;
    print!("{}", render(&result.table()?, args.format)?);
    if let Some(tf) = result.transfer {
        println!("transfer factor = {:.5} ± {:.5}", tf.value, tf.uncertainty);
    }
    match &result.best {
        Some(best) => println!(
            "best: {} > {} with s = {:.4}, b = {:.4}, Z_A = {:.4}",
            request.score,
            best.threshold,
            best.signal,
            best.background,
            best.significance.unwrap_or(f64::NAN)
        ),
        None => println!("best: none (no threshold has s > 0 and b above the floor)"),
    }
    if let Some(path) = &args.plot {
        plot_scan(path, &result)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Runs `hh4b roc`.
pub fn roc(args: RocArgs) -> Result<()> {
    let (catalog, set) = args.inputs.catalog(false)?;
    let curves = roc_curves(&catalog, &args.strategies)?;
    if curves.iter().all(|c| c.missing.is_some()) {
        let why: Vec<String> = curves
            .iter()
            .map(|c| format!("{}: {}", c.name, c.missing.as_deref().unwrap_or("")))
            .collect();
        bail!("no strategy has a ROC curve ({})", why.join("; "));
    }
    for c in &curves {
        let Some(loosest) = c.points.first() else {
            println!(
                "{}: no curve ({})",
                c.name,
                c.missing.as_deref().unwrap_or("")
            );
            continue;
        };
        println!(
            "{}: {} points, loosest s = {:.4}, b = {:.4}",
            c.name,
            c.points.len(),
            loosest.signal.value,
            loosest.background.value
        );
    }
    plot_roc(&args.plot, &curves, set.map(|s| s.luminosity_fb))?;
    println!("wrote {}", args.plot.display());
    Ok(())
}

/// The job config's `[analysis]` section, checked (`origin` names the config in errors).
pub fn analysis_section(config: &Config, origin: &str) -> Result<Option<AnalysisQueries>> {
    config
        .analysis
        .as_ref()
        .map(|section| {
            AnalysisQueries::from_table(section, &config.anchors)
                .map_err(|e| anyhow::anyhow!("{origin} [analysis]: {}", e.join("; ")))
        })
        .transpose()
}

/// Runs the `[analysis]` queries after the job, printing each result.
pub fn run_analysis(
    analysis: &AnalysisQueries,
    out_dir: &Path,
    threads: usize,
) -> Result<Vec<NamedResult>> {
    let results = analysis.run(out_dir, threads)?;
    for r in &results {
        println!(
            "query {} ({}):\n{}",
            r.name,
            shown(&r.file).display(),
            r.text
        );
        if let Some(plot) = &r.plot {
            println!("wrote {}", shown(plot).display());
        }
    }
    Ok(results)
}

fn emit(text: &str, output: Option<&Path>) -> Result<()> {
    match output {
        None => print!("{text}"),
        Some(path) => {
            hh4b_framework::atomic_file::write_atomic(path, text.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}
