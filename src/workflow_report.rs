//! `report.md` of a workflow: per pass its cut-flow (TrigReport), its timing, the results of
//! its `[analysis]` (queries, working-point scan, ROC) and its plots, linked relative to the
//! report so that the output directory can be moved or published as it is.

use crate::shard_cli::COMMIT;
use anyhow::{Context, Result};
use hh4b_framework::atomic_file::write_atomic;
use hh4b_framework::executor::RunSummary;
use hh4b_yields::queries::NamedResult;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// What one pass did.
pub struct PassOutcome {
    /// Its name (also its output subdirectory).
    pub name: String,
    /// Its config file.
    pub file: PathBuf,
    /// Cut-flow, timing and files written by the job.
    pub summary: RunSummary,
    /// Results of its `[analysis]`.
    pub results: Vec<NamedResult>,
}

/// `path` relative to `base` where it lies under it (else as it is), with `/` separators.
fn relative(path: &Path, base: &Path) -> String {
    let p = path.strip_prefix(base).unwrap_or(path);
    p.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

fn is_png(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "png")
}

/// The binary's commit and the CPU it ran on. Why the CPU: the same commit gave another
/// optimum on an AVX2 VM than on an AVX-512 one (BENCHMARKS.md "The same commit on two
/// CPUs"): the inference kernels are chosen at run time, and the toy's working points near
/// D = 1 turn on single events.
fn provenance() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("model name"))?;
            Some(line.split_once(':')?.1.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("commit {COMMIT}, on {cpu} with {}", vector_units())
}

/// The widest vector instructions this CPU has, as the kernels choose them.
fn vector_units() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            "AVX-512"
        } else if std::arch::is_x86_feature_detected!("avx2") {
            "AVX2"
        } else {
            "SSE2"
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH
    }
}

/// The report as Markdown.
pub fn render(out: &Path, title: &str, command: &str, passes: &[PassOutcome]) -> String {
    let mut md = format!("# {title}\n\n");
    let _ = writeln!(
        md,
        "Made by `hh4b run {command}` ({}): {} passes, each in its own directory beside this \
         file.\n",
        provenance(),
        passes.len()
    );
    for (i, p) in passes.iter().enumerate() {
        let t = &p.summary.time;
        let _ = writeln!(
            md,
            "## Pass {}: `{}` ({})\n",
            i + 1,
            p.name,
            p.file.display()
        );
        let _ = writeln!(
            md,
            "{} events in {:.1} s on {} thread(s), {:.0} events/s.\n",
            t.events, t.wall_seconds, t.threads, t.events_per_second
        );
        let _ = writeln!(
            md,
            "### Cut flow\n\n```text\n{}```\n",
            p.summary.trig.render()
        );
        for r in &p.results {
            let _ = writeln!(md, "### {}\n\n{}\n", r.name, r.text.trim_end());
        }
        let plots = p
            .summary
            .files
            .iter()
            .chain(p.results.iter().filter_map(|r| r.plot.as_ref()))
            .filter(|f| is_png(f));
        let mut any = false;
        for plot in plots {
            if !any {
                md.push_str("### Plots\n\n");
                any = true;
            }
            let name = plot.file_stem().unwrap_or_default().to_string_lossy();
            let _ = writeln!(md, "![{name}]({})\n", relative(plot, out));
        }
        let data: Vec<String> = p
            .summary
            .files
            .iter()
            .filter(|f| !is_png(f))
            .map(|f| format!("`{}`", relative(f, out)))
            .collect();
        if !data.is_empty() {
            let _ = writeln!(md, "Files: {}.\n", data.join(", "));
        }
    }
    md
}

/// Writes `out/report.md` atomically and returns its path.
pub fn write_report(
    out: &Path,
    title: &str,
    command: &str,
    passes: &[PassOutcome],
) -> Result<PathBuf> {
    let path = out.join("report.md");
    write_atomic(&path, render(out, title, command, passes).as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::report::{TimeReport, TrigReport};

    #[test]
    fn links_plots_relative_to_the_report_and_lists_data_files() {
        let out = Path::new("out/wf");
        let summary = RunSummary {
            trig: TrigReport {
                events_read: 10,
                events_skipped: 0,
                skipped_files: Vec::new(),
                paths: Vec::new(),
                end_modules: Vec::new(),
            },
            time: TimeReport {
                wall_seconds: 2.0,
                threads: 2,
                events: 10,
                events_per_second: 5.0,
                modules: Vec::new(),
            },
            files: vec![
                out.join("infer/plane.png"),
                out.join("infer/ntuple.parquet"),
            ],
            shard_state: None,
        };
        let results = vec![NamedResult {
            name: "roc".into(),
            text: "| a |\n|---|\n| 1 |\n".into(),
            file: out.join("infer/queries/roc.md"),
            plot: Some(out.join("infer/roc.png")),
        }];
        let passes = [PassOutcome {
            name: "infer".into(),
            file: "configs/x/infer.toml".into(),
            summary,
            results,
        }];
        let md = render(out, "Title", "configs/x.toml", &passes);
        assert!(md.starts_with("# Title\n"), "{md}");
        let made_by = format!("Made by `hh4b run configs/x.toml` (commit {COMMIT}, on ");
        assert!(md.contains(&made_by), "{md}");
        assert!(
            ["AVX-512", "AVX2", "SSE2", std::env::consts::ARCH]
                .iter()
                .any(|v| md.contains(&format!(" with {v}): 1 passes"))),
            "{md}"
        );
        assert!(
            md.contains("## Pass 1: `infer` (configs/x/infer.toml)"),
            "{md}"
        );
        assert!(md.contains("TrigReport: 10 events read"), "{md}");
        assert!(md.contains("### roc\n\n| a |"), "{md}");
        assert!(md.contains("![plane](infer/plane.png)"), "{md}");
        assert!(md.contains("![roc](infer/roc.png)"), "{md}");
        assert!(md.contains("Files: `infer/ntuple.parquet`."), "{md}");
    }
}
