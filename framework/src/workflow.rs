//! A workflow: job configs run one after another, each pass reading what earlier ones wrote.
//!
//! ```toml
//! [workflow]
//! name = "jetfree"                                   # default output directory out/jetfree
//! title = "Jet-free HH→4b on toy events"            # heading of the report (optional)
//! passes = ["jetfree/infer.toml", "jetfree/correct.toml"]   # relative to this file
//! ```
//!
//! Pass `P` (the `process.name` of its config) writes into `<out>/P`. In every string of a
//! pass config, `{workflow}` stands for the workflow's output directory `<out>`, so a later
//! pass names an earlier one's files as `{workflow}/infer/ntuple.parquet`. This is how a
//! correction derived over all events in one pass is applied in the next: both are plain
//! jobs, and the chain is in the config rather than in a shell script.

use crate::anchors::{Anchors, absolute};
use crate::config::{Config, apply_override, read_toml};
use crate::error::{ConfigError, FrameworkError, did_you_mean};
use std::path::{Path, PathBuf};

/// The placeholder for the workflow's output directory in pass configs.
pub const WORKFLOW_DIR: &str = "{workflow}";

const KEYS: [&str; 3] = ["name", "title", "passes"];

/// One pass: its config file and the config read from it.
#[derive(Debug, Clone)]
pub struct Pass {
    /// The pass config file.
    pub file: PathBuf,
    /// The config, with `{workflow}` replaced and overrides applied.
    pub config: Config,
}

impl Pass {
    /// Its name (the config's `process.name`), also its output subdirectory.
    pub fn name(&self) -> &str {
        &self.config.process.name
    }
}

/// A workflow file read with all its passes.
#[derive(Debug, Clone)]
pub struct Workflow {
    /// Its name; the default output directory is `out/<name>`.
    pub name: String,
    /// The report's heading.
    pub title: String,
    /// The passes in the order they run.
    pub passes: Vec<Pass>,
}

/// Whether the TOML file at `path` is a workflow (has a `[workflow]` table) rather than a job.
pub fn is_workflow(path: &Path) -> bool {
    read_toml(path).is_ok_and(|doc| doc.contains_key("workflow"))
}

fn error(place: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::new(place, message)
}

/// Reads the `[workflow]` table: name, title and pass files (relative to the workflow file).
fn header(path: &Path) -> Result<(String, String, Vec<PathBuf>), FrameworkError> {
    let place = path.display().to_string();
    let mut doc = read_toml(path)?;
    let mut errors = Vec::new();
    for key in doc.keys().filter(|k| *k != "workflow") {
        errors.push(error(
            &place,
            format!("unknown section '{key}' (a workflow has only [workflow])"),
        ));
    }
    let Some(toml::Value::Table(table)) = doc.remove("workflow") else {
        return Err(FrameworkError::Config(vec![error(
            &place,
            "[workflow] must be a table",
        )]));
    };
    let place = format!("{place}: [workflow]");
    for key in table.keys().filter(|k| !KEYS.contains(&k.as_str())) {
        errors.push(error(
            &place,
            format!("unknown key '{key}'{}", did_you_mean(key, KEYS)),
        ));
    }
    let name = match table.get("name") {
        Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
        _ => {
            errors.push(error(&place, "name must be a non-empty string"));
            String::new()
        }
    };
    let title = match table.get("title") {
        None => name.clone(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(_) => {
            errors.push(error(&place, "title must be a string"));
            String::new()
        }
    };
    let base = path.parent().unwrap_or(Path::new(""));
    let passes: Vec<PathBuf> = match table.get("passes") {
        Some(toml::Value::Array(a)) if !a.is_empty() => a
            .iter()
            .filter_map(|v| match v {
                toml::Value::String(s) => Some(base.join(s)),
                _ => {
                    errors.push(error(&place, "passes must be file names"));
                    None
                }
            })
            .collect(),
        _ => {
            errors.push(error(
                &place,
                "passes must be a non-empty array of config files",
            ));
            Vec::new()
        }
    };
    match errors.is_empty() {
        true => Ok((name, title, passes)),
        false => Err(FrameworkError::Config(errors)),
    }
}

/// Replaces `{workflow}` by `dir` in every string of `value`.
fn substitute(value: &mut toml::Value, dir: &str) {
    match value {
        toml::Value::String(s) if s.contains(WORKFLOW_DIR) => *s = s.replace(WORKFLOW_DIR, dir),
        toml::Value::Array(a) => a.iter_mut().for_each(|v| substitute(v, dir)),
        toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| substitute(v, dir)),
        _ => {}
    }
}

impl Workflow {
    /// The name in the `[workflow]` header of `path` (its default output directory is
    /// `out/<name>`), without reading the passes.
    pub fn name_of(path: &Path) -> Result<String, FrameworkError> {
        header(path).map(|(name, _, _)| name)
    }

    /// Reads the workflow at `path` and its passes, for output directory `out` (made absolute
    /// against the working directory, so `{workflow}` is absolute in every pass).
    ///
    /// An override `PASS:key.path=value` applies to pass `PASS` only, one without a prefix
    /// to every pass. Every problem of every pass is reported at once.
    pub fn load(path: &Path, out: &Path, overrides: &[String]) -> Result<Workflow, FrameworkError> {
        let (name, title, files) = header(path)?;
        let dir = absolute(out).display().to_string();
        let mut errors = Vec::new();
        let mut passes: Vec<Pass> = Vec::new();
        for file in files {
            let mut doc = match read_toml(&file) {
                Ok(d) => d,
                Err(FrameworkError::Config(e)) => {
                    errors.extend(e);
                    continue;
                }
                Err(e) => return Err(e),
            };
            let pass_name = doc
                .get("process")
                .and_then(|p| p.get("name"))
                .and_then(toml::Value::as_str)
                .unwrap_or_default()
                .to_string();
            let mut doc_value = toml::Value::Table(std::mem::take(&mut doc));
            substitute(&mut doc_value, &dir);
            let toml::Value::Table(mut doc) = doc_value else {
                unreachable!("a table stays a table")
            };
            let mut applied = Vec::new();
            for o in overrides {
                let assignment = match o.split_once(':') {
                    Some((pass, rest)) if !pass.contains('=') => match pass == pass_name {
                        true => rest,
                        false => continue,
                    },
                    _ => o.as_str(),
                };
                match apply_override(&mut doc, assignment) {
                    Ok(()) => applied.push(assignment),
                    Err(m) => errors.push(error(&format!("-s {o}"), m)),
                }
            }
            match Config::from_table(doc) {
                Ok(mut config) => {
                    config.anchors = Anchors::of_file(&file, applied);
                    passes.push(Pass { file, config })
                }
                Err(FrameworkError::Config(e)) => errors.extend(
                    e.into_iter()
                        .map(|e| error(&format!("{}: {}", file.display(), e.place), e.message)),
                ),
                Err(e) => return Err(e),
            }
        }
        for (i, p) in passes.iter().enumerate() {
            if passes[..i].iter().any(|q| q.name() == p.name()) {
                errors.push(error(
                    &p.file.display().to_string(),
                    format!(
                        "a second pass called '{}' (pass names are output directories)",
                        p.name()
                    ),
                ));
            }
        }
        for o in overrides {
            if let Some((pass, _)) = o.split_once(':').filter(|(p, _)| !p.contains('='))
                && !passes.iter().any(|p| p.name() == pass)
            {
                let names: Vec<&str> = passes.iter().map(Pass::name).collect();
                errors.push(error(
                    &format!("-s {o}"),
                    format!("no pass called '{pass}'{}", did_you_mean(pass, names)),
                ));
            }
        }
        match errors.is_empty() {
            true => Ok(Workflow {
                name,
                title,
                passes,
            }),
            false => Err(FrameworkError::Config(errors)),
        }
    }

    /// The output directory of `pass` under the workflow's `out`.
    pub fn pass_dir(out: &Path, pass: &Pass) -> PathBuf {
        out.join(pass.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::scratch_dir as tempfile_dir;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const PASS: &str = "[process]\nname = 'NAME'\n[source]\ntype = 'ParquetSource'\n\
                        files = ['{workflow}/first/ntuple.parquet']\n";

    #[test]
    fn passes_read_relative_to_the_workflow_with_its_directory_and_overrides() {
        let dir = tempfile_dir("workflow_ok");
        std::fs::create_dir_all(dir.join("w")).unwrap();
        write(&dir.join("w"), "a.toml", &PASS.replace("NAME", "first"));
        write(&dir.join("w"), "b.toml", &PASS.replace("NAME", "second"));
        let path = write(
            &dir,
            "wf.toml",
            "[workflow]\nname = 'wf'\npasses = ['w/a.toml', 'w/b.toml']\n",
        );
        let overrides = [
            "process.threads=3".to_string(),
            "second:process.batch_size=7".into(),
        ];
        let w = Workflow::load(&path, Path::new("out/wf"), &overrides).unwrap();
        assert_eq!((w.name.as_str(), w.title.as_str()), ("wf", "wf"));
        let names: Vec<&str> = w.passes.iter().map(Pass::name).collect();
        assert_eq!(names, ["first", "second"]);
        // `{workflow}` is the output directory made absolute, so no later step re-anchors it.
        let files = &w.passes[1].config.source.params["files"];
        let expected = crate::anchors::working_dir().join("out/wf/first/ntuple.parquet");
        assert_eq!(
            files.as_array().unwrap()[0].as_str(),
            Some(expected.to_str().unwrap())
        );
        // Each pass's paths are relative to its own file, the overrides to the working dir.
        let anchors = &w.passes[1].config.anchors;
        assert!(anchors.config_dir.ends_with("w"), "{anchors:?}");
        assert_eq!(
            anchors.overridden,
            ["process.threads", "process.batch_size"]
        );
        assert_eq!(w.passes[0].config.anchors.overridden, ["process.threads"]);
        assert_eq!(
            w.passes
                .iter()
                .map(|p| p.config.process.threads)
                .collect::<Vec<_>>(),
            [3, 3]
        );
        assert_eq!(
            w.passes
                .iter()
                .map(|p| p.config.process.batch_size)
                .collect::<Vec<_>>(),
            [1024, 7]
        );
        assert_eq!(
            Workflow::pass_dir(Path::new("o"), &w.passes[0]),
            Path::new("o/first")
        );
        assert!(is_workflow(&path) && !is_workflow(&dir.join("w/a.toml")));
        assert_eq!(Workflow::name_of(&path).unwrap(), "wf");
    }

    /// The number of problems loading `path` (with an override for a pass that does not
    /// exist), and all of them, one per line.
    fn config_errors(path: &Path) -> (usize, String) {
        let overrides = ["nope:process.threads=1".to_string()];
        match Workflow::load(path, Path::new("out"), &overrides) {
            Err(FrameworkError::Config(errors)) => {
                let all: Vec<String> = errors.iter().map(ToString::to_string).collect();
                (errors.len(), all.join("\n"))
            }
            other => panic!("expected config errors, got {other:?}"),
        }
    }

    #[test]
    fn mistakes_are_all_named() {
        let dir = tempfile_dir("workflow_bad");
        write(&dir, "a.toml", &PASS.replace("NAME", "same"));
        write(
            &dir,
            "b.toml",
            &(PASS.replace("NAME", "same") + "[modulez]\n"),
        );
        let path = write(
            &dir,
            "wf.toml",
            "[workflow]\nname = 'wf'\npases = 1\npasses = ['a.toml', 'b.toml', 'missing.toml']\n",
        );
        let (n, all) = config_errors(&path);
        assert!(
            all.contains("unknown key 'pases' (did you mean 'passes'?)"),
            "{all}"
        );
        // The header is wrong, so the passes are not read yet.
        assert_eq!(n, 1, "{all}");
        let path = write(
            &dir,
            "wf.toml",
            "[workflow]\nname = 'wf'\npasses = ['a.toml', 'b.toml', 'missing.toml']\n",
        );
        let (_, all) = config_errors(&path);
        assert!(all.contains("missing.toml: cannot read"), "{all}");
        assert!(
            all.contains("b.toml: config: unknown section 'modulez'"),
            "{all}"
        );
        assert!(all.contains("no pass called 'nope'"), "{all}");
    }

    #[test]
    fn a_second_pass_of_the_same_name_is_refused() {
        let dir = tempfile_dir("workflow_twice");
        write(&dir, "a.toml", &PASS.replace("NAME", "same"));
        let path = write(
            &dir,
            "wf.toml",
            "[workflow]\nname = 'wf'\npasses = ['a.toml', 'a.toml']\n",
        );
        let e = Workflow::load(&path, Path::new("out"), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("a second pass called 'same'"), "{e}");
    }
}
