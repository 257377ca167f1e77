//! `hh4b submit CONFIG --slurm --shards N`: a job (or each pass of a workflow) as a Slurm job
//! array of `hh4b run --shard`, then `hh4b merge` with `--dependency=afterok`; a workflow's
//! next pass waits for the merge before it. `--status DIR` shows the shards, `--resubmit DIR`
//! reruns only what did not finish (docs/SCALE.md).
//!
//! Everything about a submission is in `<out>/slurm/`: the batch scripts, `submit.json` (what
//! was submitted, with the Slurm job ids) and `logs/` (one log per shard and per merge).

use crate::shard_cli::{self, ShardDir};
use anyhow::{Context, Result, bail};
use clap::Args;
use hh4b_framework::anchors::{absolute, shown};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::shard::Shard;
use hh4b_framework::workflow::{Workflow, is_workflow};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The arguments of `hh4b submit`.
#[derive(Args)]
pub struct SubmitArgs {
    /// The job or workflow config (not with --status or --resubmit).
    config: Option<PathBuf>,
    /// Submit to Slurm (sbatch; the only batch system so far).
    #[arg(long)]
    slurm: bool,
    /// Shards per job (or per pass of a workflow).
    #[arg(long)]
    shards: Option<usize>,
    /// Slurm partition (sbatch --partition).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per shard and per merge (sbatch --time, e.g. 2:00:00).
    #[arg(long)]
    time: Option<String>,
    /// Cores per shard: the shard's --threads (sbatch --cpus-per-task).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Memory per shard (sbatch --mem, e.g. 4G).
    #[arg(long)]
    mem: Option<String>,
    /// Write and print the batch scripts and the sbatch commands; submit nothing.
    #[arg(long)]
    dry_run: bool,
    /// Override any config value, as for `hh4b run` (repeatable).
    #[arg(short = 's', long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
    /// Output directory (default out/<name>, as for `hh4b run`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Show the shards of the submission in DIR: done, running, failed, waiting.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "resubmit"])]
    status: Option<PathBuf>,
    /// Resubmit what did not finish of the submission in DIR: the failed or missing shards
    /// of the first pass not merged, its merge, and every later pass.
    #[arg(long, value_name = "DIR", conflicts_with = "config")]
    resubmit: Option<PathBuf>,
}

/// What `submit.json` records.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Submission {
    /// The config as given, the `-s` overrides, the directory they are relative to.
    config: String,
    overrides: Vec<String>,
    working_dir: PathBuf,
    /// The output directory (absolute).
    out: PathBuf,
    shards: usize,
    /// The `hh4b` that runs the jobs.
    hh4b: PathBuf,
    slurm: SlurmOptions,
    passes: Vec<PassPlan>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SlurmOptions {
    partition: Option<String>,
    time: Option<String>,
    cpus_per_task: usize,
    mem: Option<String>,
}

/// One job (or pass): its name, directory and the Slurm jobs last submitted for it.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct PassPlan {
    name: String,
    /// `--pass` for a workflow's pass.
    pass: Option<String>,
    dir: PathBuf,
    shards_job: Option<String>,
    merge_job: Option<String>,
}

/// `hh4b submit ...`.
pub fn execute(args: SubmitArgs) -> Result<()> {
    if let Some(dir) = &args.status {
        return status(dir);
    }
    if let Some(dir) = args.resubmit.clone() {
        return resubmit(&dir, args.dry_run);
    }
    let Some(config) = &args.config else {
        bail!("give a config to submit, or --status DIR / --resubmit DIR");
    };
    if !args.slurm {
        bail!("say where to submit: --slurm (the only batch system so far; docs/SCALE.md)");
    }
    let shards = args
        .shards
        .context("--shards N: how many shards per pass")?;
    Shard::new(shards, shards).map_err(anyhow::Error::msg)?;
    if args.cpus_per_task == 0 {
        bail!("--cpus-per-task must be at least 1");
    }
    let submission = plan(config, &args, shards)?;
    submit_from(submission, 0, None, None, args.dry_run)
}

/// The passes (or the one job) of `config`, checked as far as they can be before running.
fn plan(config: &Path, args: &SubmitArgs, shards: usize) -> Result<Submission> {
    let passes: Vec<Option<String>> = if is_workflow(config) {
        let out = crate::workflow_cli::output_dir(config, args.out.clone())?;
        let workflow = Workflow::load(config, &out, &args.set)?;
        workflow
            .passes
            .iter()
            .map(|p| Some(p.name().to_string()))
            .collect()
    } else {
        vec![None]
    };
    let mut plans = Vec::new();
    let mut out = None;
    for (i, pass) in passes.into_iter().enumerate() {
        let t = shard_cli::target(config, args.out.clone(), &args.set, pass.as_deref())?;
        if i == 0 {
            // The first pass reads nothing another writes: build it, so a typo fails now.
            hh4b_framework::Job::build(t.config.clone(), &hh4b_modules::registry(), t.dir.clone())?;
        }
        out = Some(t.workflow_out.clone().unwrap_or_else(|| t.dir.clone()));
        plans.push(PassPlan {
            name: t.config.process.name.clone(),
            pass,
            dir: t.dir,
            shards_job: None,
            merge_job: None,
        });
    }
    Ok(Submission {
        config: config.display().to_string(),
        overrides: args.set.clone(),
        working_dir: absolute(Path::new(".")),
        out: out.context("no passes")?,
        shards,
        hh4b: std::env::current_exe().context("cannot tell where hh4b is")?,
        slurm: SlurmOptions {
            partition: args.partition.clone(),
            time: args.time.clone(),
            cpus_per_task: args.cpus_per_task,
            mem: args.mem.clone(),
        },
        passes: plans,
    })
}

/// Submits passes `first..` (of `first`, only the shards `only`, when given), the first
/// after job `after` when given, each later one after the merge of the one before; records
/// the job ids in `submit.json`.
fn submit_from(
    mut s: Submission,
    first: usize,
    only: Option<Vec<usize>>,
    mut after: Option<String>,
    dry_run: bool,
) -> Result<()> {
    let slurm_dir = s.out.join("slurm");
    std::fs::create_dir_all(slurm_dir.join("logs"))
        .with_context(|| format!("cannot create {}", slurm_dir.display()))?;
    for k in first..s.passes.len() {
        let indices: Vec<usize> = match (&only, k == first) {
            (Some(only), true) => only.clone(),
            _ => (1..=s.shards).collect(),
        };
        let shards_script = write_script(&s, k, &slurm_dir, Step::Shards(&indices))?;
        let merge_script = write_script(&s, k, &slurm_dir, Step::Merge)?;
        let shards_job = sbatch(&shards_script, after.as_deref(), dry_run)?;
        let merge_job = sbatch(&merge_script, Some(&shards_job), dry_run)?;
        println!(
            "{}: shards {} as job {shards_job}, merge as job {merge_job}",
            s.passes[k].name,
            array_spec(&indices)
        );
        s.passes[k].shards_job = Some(shards_job);
        s.passes[k].merge_job = Some(merge_job.clone());
        after = Some(merge_job);
        if !dry_run {
            // After each pass: what is in Slurm's queue is always on record.
            let json = serde_json::to_vec_pretty(&s)?;
            let path = slurm_dir.join("submit.json");
            write_atomic(&path, &json)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
    }
    if dry_run {
        println!(
            "(dry run: nothing submitted; scripts in {})",
            shown(&slurm_dir).display()
        );
        return Ok(());
    }
    println!(
        "follow it with: hh4b submit --status {}",
        shown(&s.out).display()
    );
    Ok(())
}

/// The two batch scripts of a pass.
enum Step<'a> {
    Shards(&'a [usize]),
    Merge,
}

/// `1-4`, or `2,4` for some.
fn array_spec(indices: &[usize]) -> String {
    let contiguous = indices.windows(2).all(|w| w[1] == w[0] + 1);
    match (indices.first(), indices.last()) {
        (Some(a), Some(b)) if contiguous && a != b => format!("{a}-{b}"),
        _ => indices
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(","),
    }
}

/// A word for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Writes the batch script of one step of pass `k`; returns its path.
fn write_script(s: &Submission, k: usize, dir: &Path, step: Step) -> Result<PathBuf> {
    let p = &s.passes[k];
    let logs = dir.join("logs");
    let (file, mut options, command) = match step {
        Step::Shards(indices) => (
            format!("{}-shards.sbatch", p.name),
            vec![
                format!("--job-name=hh4b-{}", p.name),
                format!("--array={}", array_spec(indices)),
                format!(
                    "--output={}",
                    logs.join(format!("{}-shard-%a-of-{}.log", p.name, s.shards))
                        .display()
                ),
            ],
            shard_command(s, p),
        ),
        Step::Merge => (
            format!("{}-merge.sbatch", p.name),
            vec![
                format!("--job-name=hh4b-{}-merge", p.name),
                format!(
                    "--output={}",
                    logs.join(format!("{}-merge.log", p.name)).display()
                ),
            ],
            [
                path_word(&s.hh4b),
                "merge".into(),
                path_word(&p.dir),
                "--quiet".into(),
            ]
            .join(" "),
        ),
    };
    options.push(format!("--cpus-per-task={}", s.slurm.cpus_per_task));
    options.push(format!("--chdir={}", s.working_dir.display()));
    let given = [
        ("partition", &s.slurm.partition),
        ("time", &s.slurm.time),
        ("mem", &s.slurm.mem),
    ];
    options.extend(
        given
            .iter()
            .filter_map(|(name, v)| v.as_ref().map(|v| format!("--{name}={v}"))),
    );
    let mut text = String::from("#!/bin/bash\n");
    for o in options {
        text.push_str(&format!("#SBATCH {o}\n"));
    }
    text.push_str(&format!("exec {command}\n"));
    let path = dir.join(file);
    write_atomic(&path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// A path as a shell word.
fn path_word(p: &Path) -> String {
    quote(&p.display().to_string())
}

/// The command of one array task: its shard of the job, or of the pass, on its cores.
fn shard_command(s: &Submission, p: &PassPlan) -> String {
    // A job's --out is its own directory; a workflow's, the workflow's.
    let out = match p.pass {
        Some(_) => &s.out,
        None => &p.dir,
    };
    let mut cmd = vec![
        path_word(&s.hh4b),
        "run".into(),
        quote(&s.config),
        "--shard".into(),
        format!("\"$SLURM_ARRAY_TASK_ID/{}\"", s.shards),
        "--threads".into(),
        s.slurm.cpus_per_task.to_string(),
        "--out".into(),
        path_word(out),
        "--quiet".into(),
    ];
    if let Some(pass) = &p.pass {
        cmd.extend(["--pass".into(), quote(pass)]);
    }
    for o in &s.overrides {
        cmd.extend(["-s".into(), quote(o)]);
    }
    cmd.join(" ")
}

/// Submits `script` (after job `after` succeeded, when given); returns the job id. A job
/// whose dependency fails is cancelled, not left pending.
fn sbatch(script: &Path, after: Option<&str>, dry_run: bool) -> Result<String> {
    let mut args = vec!["--parsable".to_string()];
    if let Some(id) = after {
        args.push(format!("--dependency=afterok:{id}"));
        args.push("--kill-on-invalid-dep=yes".into());
    }
    args.push(script.display().to_string());
    if dry_run {
        println!("sbatch {}", args.join(" "));
        println!("{}", std::fs::read_to_string(script)?);
        let name = script.file_stem().unwrap_or_default().to_string_lossy();
        return Ok(format!("<{name}>"));
    }
    let out = Command::new("sbatch")
        .args(&args)
        .output()
        .context("cannot run sbatch: is Slurm installed here (tools/slurm_local.sh start)?")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    if id.is_empty() {
        bail!("sbatch printed no job id");
    }
    Ok(id)
}

fn read_submission(dir: &Path) -> Result<Submission> {
    let path = dir.join("slurm/submit.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{} has no submission ({} is missing)",
            dir.display(),
            path.display()
        )
    })?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a submission", path.display()))
}

/// Slurm's jobs of `ids` still in its queue, one per array task (`12_3`), with their state.
fn queued(ids: &[&str]) -> Result<Vec<(String, String)>> {
    if ids.is_empty() {
        return Ok(Vec::new());
    }
    let out = Command::new("squeue")
        .args(["-h", "-r", "-o", "%i %T", "-j", &ids.join(",")])
        .output()
        .context("cannot run squeue: is Slurm installed here?")?;
    // squeue exits non-zero once every id has left the queue.
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.trim().split_once(' '))
        .map(|(id, state)| (id.to_string(), state.to_string()))
        .collect())
}

/// The job ids a submission has put in Slurm's queue, last submitted.
fn job_ids(s: &Submission) -> Vec<&str> {
    s.passes
        .iter()
        .flat_map(|p| [p.shards_job.as_deref(), p.merge_job.as_deref()])
        .flatten()
        .collect()
}

/// What became of one shard.
enum ShardStatus {
    Done,
    Running,
    Waiting,
    /// Cancelled before it started (something it depends on failed).
    NotRun,
    Failed(String),
}

/// The shards of one pass, and whether the merge is newer than every shard.
struct PassState {
    shards: Vec<ShardStatus>,
    merged: bool,
}

impl PassState {
    fn count(&self, f: impl Fn(&ShardStatus) -> bool) -> usize {
        self.shards.iter().filter(|s| f(s)).count()
    }

    /// Shards (1-based) that must run again.
    fn to_rerun(&self) -> Vec<usize> {
        (1..=self.shards.len())
            .filter(|&i| !matches!(self.shards[i - 1], ShardStatus::Done))
            .collect()
    }
}

/// The last line a log says (why a shard that left no trace stopped).
fn last_line(log: &Path) -> String {
    std::fs::read_to_string(log)
        .ok()
        .and_then(|t| {
            t.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(str::to_string)
        })
        .unwrap_or_else(|| "no log".to_string())
}

fn log_of(s: &Submission, p: &PassPlan, i: usize) -> PathBuf {
    s.out.join(format!(
        "slurm/logs/{}-shard-{i}-of-{}.log",
        p.name, s.shards
    ))
}

fn pass_state(s: &Submission, p: &PassPlan, queue: &[(String, String)]) -> Result<PassState> {
    let mut shards = Vec::with_capacity(s.shards);
    let mut newest_shard = None;
    for i in 1..=s.shards {
        let dir = p.dir.join(
            Shard {
                index: i,
                count: s.shards,
            }
            .dir_name(),
        );
        let in_queue = p.shards_job.as_ref().and_then(|job| {
            let task = format!("{job}_{i}");
            queue
                .iter()
                .find(|(id, _)| *id == task)
                .map(|(_, st)| st.clone())
        });
        shards.push(match (shard_cli::shard_dir(&dir)?, in_queue) {
            (ShardDir::Done(_), _) => {
                let t = std::fs::metadata(dir.join(shard_cli::MANIFEST))?.modified()?;
                newest_shard = newest_shard.max(Some(t));
                ShardStatus::Done
            }
            (ShardDir::Failed(e), None) => ShardStatus::Failed(e),
            (_, Some(state)) if state == "PENDING" => ShardStatus::Waiting,
            (_, Some(_)) => ShardStatus::Running,
            (_, None) if !log_of(s, p, i).exists() => ShardStatus::NotRun,
            (_, None) => ShardStatus::Failed(format!(
                "stopped without a trace; its log ends: {}",
                last_line(&log_of(s, p, i))
            )),
        });
    }
    let merged = std::fs::metadata(p.dir.join("merged.json")).and_then(|m| m.modified());
    let all_done = shards.iter().all(|x| matches!(x, ShardStatus::Done));
    let merged = all_done && matches!((merged, newest_shard), (Ok(m), Some(t)) if m >= t);
    Ok(PassState { shards, merged })
}

/// `hh4b submit --status DIR`.
fn status(dir: &Path) -> Result<()> {
    let s = read_submission(&absolute(dir))?;
    let queue = queued(&job_ids(&s))?;
    let mut t = hh4b_framework::report::Table::new(&[
        "pass", "shards", "done", "running", "waiting", "failed", "not run", "merged",
    ]);
    let mut notes = Vec::new();
    for p in &s.passes {
        let st = pass_state(&s, p, &queue)?;
        t.row(vec![
            p.name.clone(),
            s.shards.to_string(),
            st.count(|x| matches!(x, ShardStatus::Done)).to_string(),
            st.count(|x| matches!(x, ShardStatus::Running)).to_string(),
            st.count(|x| matches!(x, ShardStatus::Waiting)).to_string(),
            st.count(|x| matches!(x, ShardStatus::Failed(_)))
                .to_string(),
            st.count(|x| matches!(x, ShardStatus::NotRun)).to_string(),
            if st.merged { "yes" } else { "no" }.to_string(),
        ]);
        for (i, x) in st.shards.iter().enumerate() {
            if let ShardStatus::Failed(e) = x {
                notes.push(format!(
                    "{} shard {}/{}: failed: {} (log: {})",
                    p.name,
                    i + 1,
                    s.shards,
                    e.lines().next().unwrap_or_default(),
                    shown(&log_of(&s, p, i + 1)).display()
                ));
            }
        }
    }
    println!("{}", shown(&s.out).display());
    print!("{}", t.render());
    for n in notes {
        println!("{n}");
    }
    match queue.is_empty() {
        true => println!("no job of this submission is in Slurm's queue"),
        false => println!(
            "in Slurm's queue: {}",
            queue
                .iter()
                .map(|(id, st)| format!("{id} {st}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
    Ok(())
}

/// `hh4b submit --resubmit DIR`.
fn resubmit(dir: &Path, dry_run: bool) -> Result<()> {
    let s = read_submission(&absolute(dir))?;
    let queue = queued(&job_ids(&s))?;
    if !queue.is_empty() {
        let ids: Vec<&str> = queue.iter().map(|(id, _)| id.as_str()).collect();
        bail!(
            "jobs of this submission are still in Slurm's queue ({}): wait for them, or scancel \
             them, before resubmitting",
            ids.join(", ")
        );
    }
    for (k, p) in s.passes.iter().enumerate() {
        let st = pass_state(&s, p, &queue)?;
        if st.merged {
            continue;
        }
        let missing = st.to_rerun();
        println!(
            "{}: resubmitting shard(s) {} of {}, its merge and every later pass",
            p.name,
            if missing.is_empty() {
                "none".to_string()
            } else {
                array_spec(&missing)
            },
            s.shards
        );
        if missing.is_empty() {
            // Every shard finished: only the merge (and what follows) is left.
            return submit_merge_then_rest(s, k, dry_run);
        }
        return submit_from(s, k, Some(missing), None, dry_run);
    }
    println!("every pass is merged: nothing to resubmit");
    Ok(())
}

/// Submits the merge of pass `k` alone, then passes `k+1..` in full.
fn submit_merge_then_rest(mut s: Submission, k: usize, dry_run: bool) -> Result<()> {
    let slurm_dir = s.out.join("slurm");
    let merge_script = write_script(&s, k, &slurm_dir, Step::Merge)?;
    let merge_job = sbatch(&merge_script, None, dry_run)?;
    println!("{}: merge as job {merge_job}", s.passes[k].name);
    s.passes[k].merge_job = Some(merge_job.clone());
    if !dry_run {
        write_atomic(
            &slurm_dir.join("submit.json"),
            &serde_json::to_vec_pretty(&s)?,
        )?;
    }
    submit_from(s, k + 1, None, Some(merge_job), dry_run)
}
