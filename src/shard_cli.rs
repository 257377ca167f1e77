//! `hh4b run CONFIG --shard I/N [--pass P]` and `hh4b merge OUT [SHARD_DIR...]`: a job (or
//! one pass of a workflow) split into N shards, each in `<job dir>/shard-I-of-N`, and the
//! shards merged into what the unsharded job writes (docs/SCALE.md).
//!
//! A shard's directory says what it is: `shard.json` (which shard, of which config and
//! commit, written last, so it exists only when the shard finished), `shard.state` (what
//! the merge needs besides the files) or `shard.failed` (the error it stopped with).

use crate::workflow_report::{PassOutcome, write_report};
use anyhow::{Context, Result, bail};
use hh4b_framework::anchors::{absolute, shown};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::executor::{RunOptions, RunSummary, ShardInput, ShardState, run};
use hh4b_framework::report::{TimeReport, TrigReport};
use hh4b_framework::shard::Shard;
use hh4b_framework::workflow::{Workflow, is_workflow};
use hh4b_framework::{Config, Job};
use hh4b_yields::queries::NamedResult;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Written last by a finished shard.
pub const MANIFEST: &str = "shard.json";
/// What the merge needs of a shard besides its files.
const STATE: &str = "shard.state";
/// The error a failed shard stopped with.
pub const FAILED: &str = "shard.failed";
/// What a merged pass leaves for the workflow's report.
const MERGED: &str = "merged.json";

/// The commit `hh4b` was built from (build.rs).
pub const COMMIT: &str = env!("HH4B_COMMIT");

/// What a shard is, in its `shard.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// `I/N`.
    pub shard: Shard,
    /// The config (or workflow) file as given, and absolute.
    pub config_as_given: String,
    pub config: PathBuf,
    /// The pass of a workflow, and the workflow's output directory.
    pub pass: Option<String>,
    pub workflow_out: Option<PathBuf>,
    /// The `-s` overrides, and the directory relative command-line paths were read from.
    pub overrides: Vec<String>,
    pub working_dir: PathBuf,
    /// A digest of the config as the job saw it, and the commit of the binary.
    pub digest: String,
    pub commit: String,
    /// Events the shard read.
    pub events: u64,
}

/// A job, or one pass of a workflow, as `--shard` and the merge see it.
pub struct Target {
    pub config: Config,
    /// The config as given on the command line (for messages and the report).
    pub origin: String,
    /// The job's (or pass's) output directory, where the shards' directories are.
    pub dir: PathBuf,
    pub pass: Option<String>,
    pub workflow_out: Option<PathBuf>,
}

/// Reads the job, or pass `pass` of the workflow, at `path`; `out` as `hh4b run` takes it.
pub fn target(
    path: &Path,
    out: Option<PathBuf>,
    overrides: &[String],
    pass: Option<&str>,
) -> Result<Target> {
    let origin = path.display().to_string();
    if !is_workflow(path) {
        if let Some(pass) = pass {
            bail!("{origin} is a job, not a workflow: it has no pass '{pass}'");
        }
        let config = Config::load(path, overrides)?;
        let dir = absolute(&out.unwrap_or_else(|| Path::new("out").join(&config.process.name)));
        return Ok(Target {
            config,
            origin,
            dir,
            pass: None,
            workflow_out: None,
        });
    }
    let workflow_out = crate::workflow_cli::output_dir(path, out)?;
    let workflow = Workflow::load(path, &workflow_out, overrides)?;
    let names: Vec<&str> = workflow.passes.iter().map(|p| p.name()).collect();
    let Some(pass) = pass else {
        bail!(
            "{origin} is a workflow: it is split pass by pass, each after the one before is \
             merged (--pass {}); `hh4b submit` does it all",
            names.join(" | ")
        );
    };
    let Some(p) = workflow.passes.iter().find(|p| p.name() == pass) else {
        bail!(
            "{origin} has no pass '{pass}' (its passes: {})",
            names.join(", ")
        );
    };
    Ok(Target {
        config: p.config.clone(),
        origin,
        dir: Workflow::pass_dir(&workflow_out, p),
        pass: Some(pass.to_string()),
        workflow_out: Some(workflow_out),
    })
}

/// A digest of what the job does: the config as read, except the thread count (which
/// changes no output).
pub fn digest(config: &Config) -> String {
    let mut config = config.clone();
    config.process.threads = 0;
    // FNV-1a: stable across builds and platforms, unlike std's hasher.
    let hash = format!("{config:?}")
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        });
    format!("{hash:016x}")
}

/// `hh4b run PATH --shard I/N`: runs one shard into `<job dir>/shard-I-of-N`.
pub fn run_shard(
    path: &Path,
    out: Option<PathBuf>,
    overrides: &[String],
    pass: Option<&str>,
    shard: Shard,
    quiet: bool,
) -> Result<()> {
    let t = target(path, out, overrides, pass)?;
    let dir = t.dir.join(shard.dir_name());
    for marker in [MANIFEST, STATE, FAILED] {
        match std::fs::remove_file(dir.join(marker)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(e).with_context(|| format!("cannot clear {}", dir.display()));
            }
            _ => {}
        }
    }
    let manifest = Manifest {
        shard,
        config_as_given: t.origin.clone(),
        config: absolute(path),
        pass: t.pass.clone(),
        workflow_out: t.workflow_out.clone(),
        overrides: overrides.to_vec(),
        working_dir: absolute(Path::new(".")),
        digest: digest(&t.config),
        commit: COMMIT.to_string(),
        events: 0,
    };
    println!(
        "== shard {shard} of {} -> {}",
        t.origin,
        shown(&dir).display()
    );
    match run_and_save(t.config, &dir, manifest, quiet) {
        Ok(()) => Ok(()),
        Err(e) => {
            // Best effort: the error is also what the command prints.
            let _ = std::fs::create_dir_all(&dir)
                .and_then(|()| std::fs::write(dir.join(FAILED), format!("{e:#}\n")));
            Err(e)
        }
    }
}

fn run_and_save(config: Config, dir: &Path, mut manifest: Manifest, quiet: bool) -> Result<()> {
    let job = Job::build(config, &hh4b_modules::registry(), dir.to_path_buf())?;
    crate::run_cli::print_warnings(&job.warnings);
    let options = RunOptions {
        progress: !quiet,
        shard: Some(manifest.shard),
        ..Default::default()
    };
    let summary = run(job, &options)?;
    let state = summary
        .shard_state
        .as_ref()
        .context("internal: a shard without its state")?;
    state.write(&dir.join(STATE))?;
    manifest.events = state.events();
    let json = serde_json::to_vec_pretty(&manifest)?;
    write_atomic(&dir.join(MANIFEST), &json)
        .with_context(|| format!("cannot write {}", dir.join(MANIFEST).display()))?;
    crate::run_cli::print_summary(&summary, quiet);
    Ok(())
}

/// A shard directory's state as the merge and `hh4b submit --status` see it.
pub enum ShardDir {
    Done(Manifest),
    Failed(String),
    /// Started (the directory exists) but neither finished nor failed: running, or killed.
    Unfinished,
    Absent,
}

/// Reads what a shard directory says of itself.
pub fn shard_dir(dir: &Path) -> Result<ShardDir> {
    let manifest = dir.join(MANIFEST);
    if manifest.exists() {
        let text = std::fs::read_to_string(&manifest)
            .with_context(|| format!("cannot read {}", manifest.display()))?;
        let m = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a shard manifest", manifest.display()))?;
        return Ok(ShardDir::Done(m));
    }
    if let Ok(error) = std::fs::read_to_string(dir.join(FAILED)) {
        return Ok(ShardDir::Failed(error.trim().to_string()));
    }
    Ok(if dir.is_dir() {
        ShardDir::Unfinished
    } else {
        ShardDir::Absent
    })
}

/// The shard directories in `dir` (`shard-I-of-N`), in shard order.
fn shard_dirs_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found: Vec<(Shard, PathBuf)> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let (i, n) = name.strip_prefix("shard-")?.split_once("-of-")?;
            let shard = Shard::new(i.parse().ok()?, n.parse().ok()?).ok()?;
            Some((shard, e.path()))
        })
        .collect();
    found.sort_by_key(|(s, _)| (s.count, s.index));
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// The arguments of `hh4b merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The job's (or pass's) output directory: where the merged outputs go.
    out: PathBuf,
    /// Shard directories (default: every shard-I-of-N in OUT).
    shards: Vec<PathBuf>,
    /// No report tables.
    #[arg(long)]
    quiet: bool,
}

/// `hh4b merge ...`.
pub fn merge(a: MergeArgs) -> Result<()> {
    merge_shards(&a.out, a.shards, a.quiet)
}

/// `hh4b merge OUT [SHARD_DIR...]`: checks that the shards are exactly the N of one config
/// and commit, then merges them into `out` (the shards found in `out` when none are given).
fn merge_shards(out: &Path, dirs: Vec<PathBuf>, quiet: bool) -> Result<()> {
    let out = absolute(out);
    let dirs: Vec<PathBuf> = match dirs.is_empty() {
        true => shard_dirs_in(&out)?,
        false => dirs.iter().map(|d| absolute(d)).collect(),
    };
    let manifests = check_shards(&out, &dirs)?;
    let first = &manifests[0].1;
    // Relative command-line values mean what they meant to the shards.
    std::env::set_current_dir(&first.working_dir)
        .with_context(|| format!("cannot enter {}", first.working_dir.display()))?;
    let t = target(
        Path::new(&first.config_as_given),
        first.workflow_out.clone(),
        &first.overrides,
        first.pass.as_deref(),
    )?;
    if digest(&t.config) != first.digest {
        bail!(
            "{} has changed since the shards ran (its digest is {}, theirs {}): rerun them",
            first.config.display(),
            digest(&t.config),
            first.digest
        );
    }
    let mut shards = Vec::with_capacity(manifests.len());
    for (dir, _) in &manifests {
        shards.push(ShardInput {
            state: ShardState::read(&dir.join(STATE))?,
            dir: dir.clone(),
        });
    }
    println!(
        "== merging {} shards of {}{} -> {}",
        shards.len(),
        first.config_as_given,
        first
            .pass
            .as_ref()
            .map(|p| format!(" (pass {p})"))
            .unwrap_or_default(),
        shown(&out).display()
    );
    let analysis = crate::yields_cli::analysis_section(&t.config, &first.config_as_given)?;
    let threads = t.config.process.threads;
    let job = Job::build(t.config, &hh4b_modules::registry(), out.clone())?;
    crate::run_cli::print_warnings(&job.warnings);
    let summary = hh4b_framework::executor::merge(job, &shards)?;
    crate::run_cli::print_summary(&summary, quiet);
    let results = match analysis {
        Some(analysis) => {
            crate::run_cli::warn_skipped_files(&summary);
            crate::yields_cli::run_analysis(&analysis, &out, threads)?
        }
        None => Vec::new(),
    };
    let merged = Merged {
        files: summary.files.clone(),
        results: results.iter().map(SavedResult::from).collect(),
    };
    write_atomic(&out.join(MERGED), &serde_json::to_vec_pretty(&merged)?)
        .with_context(|| format!("cannot write {}", out.join(MERGED).display()))?;
    if let (Some(pass), Some(workflow_out)) = (&first.pass, &first.workflow_out) {
        workflow_report_if_last(first, pass, workflow_out)?;
    }
    Ok(())
}

/// Every shard finished, exactly once, of one config and commit: each with its manifest.
fn check_shards(out: &Path, dirs: &[PathBuf]) -> Result<Vec<(PathBuf, Manifest)>> {
    if dirs.is_empty() {
        bail!("no shard directories (shard-I-of-N) in {}", out.display());
    }
    let (mut done, mut problems) = read_shards(dirs)?;
    problems.extend(mismatches(&done));
    problems.extend(coverage(out, dirs, &done));
    if !problems.is_empty() {
        bail!(
            "cannot merge into {}: {} problem(s):\n  - {}\nrerun what failed (`hh4b submit \
             --resubmit DIR`, or `hh4b run ... --shard I/N`), then merge again",
            out.display(),
            problems.len(),
            problems.join("\n  - ")
        );
    }
    done.sort_by_key(|(_, m)| m.shard.index);
    Ok(done)
}

/// The finished shards with their manifests, and a line for each that did not finish.
fn read_shards(dirs: &[PathBuf]) -> Result<(Vec<(PathBuf, Manifest)>, Vec<String>)> {
    let mut done = Vec::new();
    let mut problems = Vec::new();
    for dir in dirs {
        let d = dir.display();
        match shard_dir(dir)? {
            ShardDir::Done(m) => done.push((dir.clone(), m)),
            ShardDir::Failed(e) => problems.push(format!("{d}: failed: {e}")),
            ShardDir::Unfinished => problems.push(format!(
                "{d}: did not finish (still running, or killed: see its log)"
            )),
            ShardDir::Absent => problems.push(format!(
                "{d}: missing (no such directory: the shard never ran)"
            )),
        }
    }
    Ok((done, problems))
}

/// A line for each shard of another split, config or commit than the first.
fn mismatches(done: &[(PathBuf, Manifest)]) -> Vec<String> {
    let Some((first_dir, m)) = done.first() else {
        return Vec::new();
    };
    let pass = |m: &Manifest| {
        m.pass
            .as_ref()
            .map(|p| format!(" pass {p}"))
            .unwrap_or_default()
    };
    let mut problems = Vec::new();
    for (dir, other) in done {
        let d = dir.display();
        if other.shard.count != m.shard.count {
            problems.push(format!(
                "{d}: shard {} of another split (not of {})",
                other.shard, m.shard.count
            ));
        } else if other.digest != m.digest || other.config != m.config || other.pass != m.pass {
            problems.push(format!(
                "{d}: shard of another config ({}{}, digest {}) than {} ({}{}, digest {})",
                other.config.display(),
                pass(other),
                other.digest,
                first_dir.display(),
                m.config.display(),
                pass(m),
                m.digest
            ));
        } else if other.commit != m.commit {
            problems.push(format!(
                "{d}: run by hh4b of commit {}, {} by commit {}",
                other.commit,
                first_dir.display(),
                m.commit
            ));
        }
    }
    problems
}

/// A line for each shard of 1..=N that no finished shard is (and no directory given was
/// meant to be), or that two are.
fn coverage(out: &Path, dirs: &[PathBuf], done: &[(PathBuf, Manifest)]) -> Vec<String> {
    let Some((_, m)) = done.first() else {
        return Vec::new();
    };
    let n = m.shard.count;
    let mut problems = Vec::new();
    for i in 1..=n {
        let with: Vec<String> = done
            .iter()
            .filter(|(_, o)| o.shard == Shard { index: i, count: n })
            .map(|(d, _)| d.display().to_string())
            .collect();
        let expected = out.join(Shard { index: i, count: n }.dir_name());
        match with.len() {
            0 if !dirs.contains(&expected) => {
                problems.push(format!("shard {i}/{n} is missing ({})", expected.display()))
            }
            0 | 1 => {}
            _ => problems.push(format!("shard {i}/{n} is there twice: {}", with.join(", "))),
        }
    }
    problems
}

/// A query's result as the report needs it.
#[derive(Serialize, Deserialize)]
struct SavedResult {
    name: String,
    text: String,
    file: PathBuf,
    plot: Option<PathBuf>,
}

impl From<&NamedResult> for SavedResult {
    fn from(r: &NamedResult) -> Self {
        SavedResult {
            name: r.name.clone(),
            text: r.text.clone(),
            file: r.file.clone(),
            plot: r.plot.clone(),
        }
    }
}

/// What a merged pass leaves for the workflow's report (`merged.json`).
#[derive(Serialize, Deserialize)]
struct Merged {
    files: Vec<PathBuf>,
    results: Vec<SavedResult>,
}

/// After the last pass of a workflow is merged: its `report.md`, from every merged pass.
fn workflow_report_if_last(first: &Manifest, pass: &str, workflow_out: &Path) -> Result<()> {
    let path = Path::new(&first.config_as_given);
    let workflow = Workflow::load(path, workflow_out, &first.overrides)?;
    if workflow.passes.last().map(|p| p.name()) != Some(pass) {
        return Ok(());
    }
    let mut outcomes = Vec::new();
    for p in &workflow.passes {
        let dir = Workflow::pass_dir(workflow_out, p);
        let read = |name: &str| -> Result<String> {
            std::fs::read_to_string(dir.join(name))
                .with_context(|| format!("pass '{}' is not merged yet", p.name()))
        };
        let merged: Merged = serde_json::from_str(&read(MERGED)?)?;
        let trig: TrigReport = serde_json::from_str(&read("trig_report.json")?)?;
        let time: TimeReport = serde_json::from_str(&read("time_report.json")?)?;
        outcomes.push(PassOutcome {
            name: p.name().to_string(),
            file: p.file.clone(),
            summary: RunSummary {
                trig,
                time,
                files: merged.files,
                shard_state: None,
            },
            results: merged
                .results
                .into_iter()
                .map(|r| NamedResult {
                    name: r.name,
                    text: r.text,
                    file: r.file,
                    plot: r.plot,
                })
                .collect(),
        });
    }
    let report = write_report(
        workflow_out,
        &workflow.title,
        &first.config_as_given,
        &outcomes,
    )?;
    println!("report: {}", shown(&report).display());
    Ok(())
}
