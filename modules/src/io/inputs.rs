//! What file sources share: expanding file patterns, and checking that every file has the
//! columns of the first.

use hh4b_framework::ModuleError;
use hh4b_framework::arrow::datatypes::Schema;
use hh4b_framework::column::type_name;
use hh4b_framework::report::SkippedFile;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The files of `patterns`, in the order given (the matches of a glob sorted by name).
pub(crate) fn expand(patterns: &[String]) -> Result<Vec<PathBuf>, ModuleError> {
    let mut out = Vec::new();
    for p in patterns {
        if !p.contains(['*', '?', '[']) {
            out.push(PathBuf::from(p));
            continue;
        }
        let mut matches: Vec<PathBuf> = glob::glob(p)
            .map_err(|e| ModuleError::config(format!("bad file pattern '{p}': {e}")))?
            .filter_map(Result::ok)
            .collect();
        if matches.is_empty() {
            return Err(ModuleError::config(format!("no file matches '{p}'")));
        }
        matches.sort();
        out.extend(matches);
    }
    if out.is_empty() {
        return Err(ModuleError::config("no input files"));
    }
    Ok(out)
}

/// Checks that `other` (of file `path`) has every column of `first` (of `first_path`) with
/// the same type.
pub(crate) fn check_same(
    first: &Schema,
    first_path: &Path,
    other: &Schema,
    path: &Path,
) -> Result<(), ModuleError> {
    for f in first.fields() {
        match other.field_with_name(f.name()) {
            Err(_) => {
                return Err(ModuleError::config(format!(
                    "{} has no column '{}', which {} has",
                    path.display(),
                    f.name(),
                    first_path.display()
                )));
            }
            Ok(o) if o.data_type() != f.data_type() => {
                return Err(ModuleError::config(format!(
                    "{}: column '{}' is {}, but {} in {}",
                    path.display(),
                    f.name(),
                    type_name(o.data_type()),
                    type_name(f.data_type()),
                    first_path.display()
                )));
            }
            Ok(_) => {}
        }
    }
    Ok(())
}

/// "a.parquet", or "a.parquet and 3 more files", for messages.
pub(crate) fn origin<'a>(mut paths: impl ExactSizeIterator<Item = &'a Path>) -> String {
    let n = paths.len();
    let first = paths
        .next()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    match n {
        0 | 1 => first,
        n => format!("{first} and {} more files", n - 1),
    }
}

/// What a file source does with an input file it cannot open or decode: a truncated or
/// corrupt file, one without the columns (or with other types than) the first has.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OnBadFile {
    /// Stop before the first event, naming the file (the default).
    #[default]
    Fail,
    /// Leave it out, and name it with the reason in the TrigReport (`skipped_files`).
    Skip,
}

/// The files a source left out, under its [`OnBadFile`].
#[derive(Debug, Default)]
pub(crate) struct BadFiles {
    policy: OnBadFile,
    pub skipped: Vec<SkippedFile>,
}

impl BadFiles {
    pub fn new(policy: OnBadFile) -> Self {
        BadFiles {
            policy,
            skipped: Vec::new(),
        }
    }

    /// What opening `path` gave: the file, or (when skipping) `None` and the file noted.
    pub fn check<T>(
        &mut self,
        path: &Path,
        opened: Result<T, ModuleError>,
    ) -> Result<Option<T>, ModuleError> {
        match (opened, self.policy) {
            (Ok(t), _) => Ok(Some(t)),
            // Every input file is opened while the source is built: a bad one refuses the job.
            (Err(e), OnBadFile::Fail) => Err(ModuleError::config(e)),
            (Err(e), OnBadFile::Skip) => {
                self.skipped.push(SkippedFile {
                    file: path.display().to_string(),
                    reason: e.to_string(),
                });
                Ok(None)
            }
        }
    }

    /// The error when no file is left.
    pub fn none_left(&self) -> ModuleError {
        match self.skipped.len() {
            0 => ModuleError::config("no input files"),
            n => ModuleError::config(format!(
                "every input file was skipped ({n}): {}",
                self.skipped
                    .iter()
                    .map(|f| format!("{}: {}", f.file, f.reason))
                    .collect::<Vec<_>>()
                    .join("; ")
            )),
        }
    }
}
