//! `hh4b run WORKFLOW` and `hh4b validate WORKFLOW`: the passes of a workflow one after
//! another, each into `<out>/<pass>`, then `<out>/report.md`.

use crate::workflow_report::{PassOutcome, write_report};
use anyhow::Result;
use hh4b_framework::anchors::{absolute, shown};
use hh4b_framework::workflow::{Pass, Workflow};
use hh4b_framework::{ConfigError, FrameworkError, Job};
use std::path::{Path, PathBuf};

/// The output directory of a workflow, absolute: `--out`, else `out/<name>` in the working
/// directory (docs/ARCHITECTURE.md, "Relative paths").
pub(crate) fn output_dir(path: &Path, out: Option<PathBuf>) -> Result<PathBuf> {
    let out = match out {
        Some(out) => out,
        // The name is in the header; reading the passes needs the directory first.
        None => Path::new("out").join(Workflow::name_of(path)?),
    };
    Ok(absolute(&out))
}

/// Runs every pass, stopping at the first that fails, then writes the report.
pub fn run(path: &Path, out: Option<PathBuf>, overrides: &[String], quiet: bool) -> Result<()> {
    let out = output_dir(path, out)?;
    let workflow = Workflow::load(path, &out, overrides)?;
    let mut outcomes = Vec::new();
    for (i, pass) in workflow.passes.iter().enumerate() {
        let dir = Workflow::pass_dir(&out, pass);
        println!(
            "== pass {} of {}: {} ({}) -> {}",
            i + 1,
            workflow.passes.len(),
            pass.name(),
            pass.file.display(),
            shown(&dir).display()
        );
        let origin = pass.file.display().to_string();
        let (summary, results) =
            crate::run_cli::run_pass(pass.config.clone(), &origin, &dir, quiet)
                .map_err(|e| in_pass(e, pass))?;
        outcomes.push(PassOutcome {
            name: pass.name().to_string(),
            file: pass.file.clone(),
            summary,
            results,
        });
    }
    let report = write_report(
        &out,
        &workflow.title,
        &path.display().to_string(),
        &outcomes,
    )?;
    println!("report: {}", shown(&report).display());
    Ok(())
}

/// Names the pass in an error: in each place of a config error (printed one per line), as
/// context otherwise.
fn in_pass(e: anyhow::Error, pass: &Pass) -> anyhow::Error {
    let origin = format!("pass '{}' ({})", pass.name(), pass.file.display());
    match e.downcast::<FrameworkError>() {
        Ok(FrameworkError::Config(errors)) => FrameworkError::Config(
            errors
                .into_iter()
                .map(|c| ConfigError::new(format!("{origin}: {}", c.place), c.message))
                .collect(),
        )
        .into(),
        Ok(other) => anyhow::Error::from(other).context(origin),
        Err(e) => e.context(origin),
    }
}

/// Checks every pass config as `hh4b validate` checks a job. A later pass usually reads what
/// an earlier one writes: problems that name a file under the workflow's output directory are
/// expected before the earlier passes have run and are only counted; any other problem fails.
pub fn validate(path: &Path, overrides: &[String]) -> Result<()> {
    let out = output_dir(path, None)?;
    let workflow = Workflow::load(path, &out, overrides)?;
    let under_out = out.display().to_string();
    for (i, pass) in workflow.passes.iter().enumerate() {
        let origin = pass.file.display().to_string();
        crate::yields_cli::analysis_section(&pass.config, &origin)?;
        let dir = Workflow::pass_dir(&out, pass);
        match Job::build(pass.config.clone(), &hh4b_modules::registry(), dir) {
            Ok(job) => {
                crate::run_cli::print_warnings(&job.warnings);
                println!("{origin}: OK");
            }
            Err(FrameworkError::Config(errors)) if i > 0 => {
                let (pending, real): (Vec<_>, Vec<_>) = errors
                    .into_iter()
                    .partition(|e| e.message.contains(&under_out));
                if !real.is_empty() {
                    return Err(in_pass(FrameworkError::Config(real).into(), pass));
                }
                println!(
                    "{origin}: OK as far as it can be checked now ({} input(s) under {under_out} \
                     not written yet: run the workflow to check the rest)",
                    pending.len()
                );
            }
            Err(e) => return Err(in_pass(e.into(), pass)),
        }
    }
    println!("{}: OK ({} passes)", path.display(), workflow.passes.len());
    Ok(())
}
