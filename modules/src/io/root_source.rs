//! `RootSource`: events from ROOT TTrees, streamed basket by basket (`hh4b-rootio`).
//!
//! Every file's tree is opened when the job is built: a missing tree or branch, a branch of a
//! type that cannot be read, a truncated file or files whose branches differ are reported
//! before the first event. Each batch is an entry range of one file, read and uncompressed
//! by whichever worker picks it up (only the baskets that overlap the range), so decoding
//! runs on all threads and memory does not grow with the file. A batch ends at a cluster
//! boundary (every branch read starts a basket there) when one is in reach, so that no
//! basket is uncompressed twice.

use super::inputs::{BadFiles, OnBadFile, check_same, expand, origin};
use hh4b_framework::arrow::datatypes::SchemaRef;
use hh4b_framework::error::did_you_mean;
use hh4b_framework::report::SkippedFile;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use hh4b_rootio::RootTree;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

fn default_tree() -> String {
    "tree".into()
}

/// Parameters of [`RootSource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RootSourceParams {
    /// Input files or glob patterns, read in the order given (the matches of a glob sorted by name).
    #[schemars(extend("x-path" = true))]
    pub files: Vec<String>,
    /// The TTree read in every file (the paper's ntupler writes `tree`).
    #[serde(default = "default_tree")]
    pub tree: String,
    /// Branches to read, in the tree's order; all readable ones when omitted (branches of
    /// types that cannot be read, such as strings or split objects, are then left out).
    #[serde(default)]
    pub columns: Option<Vec<String>>,
    /// A file that cannot be opened or decoded: "fail" (the default) or "skip" (named in the
    /// TrigReport's `skipped_files`).
    #[serde(default)]
    pub on_bad_file: OnBadFile,
}

/// One opened input file: its tree and the branches read from it.
struct InputFile {
    tree: Arc<RootTree>,
    columns: Arc<Vec<usize>>,
}

/// Reads events from ROOT files in order.
pub struct RootSource {
    files: Vec<InputFile>,
    schema: SchemaRef,
    /// Position: file, first entry not yet handed out.
    file: usize,
    next: u64,
    /// One past the last file to read.
    end: usize,
    /// Files left out (`on_bad_file = "skip"`).
    skipped: Vec<SkippedFile>,
}

/// The indices of the named branches (all readable ones if `None`), in the tree's order.
fn resolve(tree: &RootTree, names: Option<&[String]>) -> Result<Vec<usize>, ModuleError> {
    let Some(names) = names else {
        return Ok(tree.readable());
    };
    let mut out = Vec::with_capacity(names.len());
    for name in names {
        let i = tree.branch_index(name).ok_or_else(|| {
            let hint = did_you_mean(name, tree.branches().iter().map(|b| b.name.as_str()));
            ModuleError::batch(tree.no_branch(name, hint))
        })?;
        out.push(i);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Opens the tree of one file with the branches of the first file (`first`: its schema and
/// path) or those asked for.
fn open_file(
    path: &Path,
    p: &RootSourceParams,
    first: Option<(&SchemaRef, &Path)>,
) -> Result<(InputFile, SchemaRef), ModuleError> {
    let tree = RootTree::open(path, &p.tree).map_err(ModuleError::batch)?;
    let columns = match first {
        None => resolve(&tree, p.columns.as_deref())?,
        Some((schema, _)) => {
            let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
            resolve(&tree, Some(&names))?
        }
    };
    let found = tree.schema(&columns).map_err(ModuleError::batch)?;
    if let Some((schema, first_path)) = first {
        check_same(schema, first_path, &found, path)?;
    }
    let file = InputFile {
        tree: Arc::new(tree),
        columns: Arc::new(columns),
    };
    Ok((file, found))
}

impl Configurable for RootSource {
    const TYPE: &'static str = "RootSource";
    const SUMMARY: &'static str = "Reads events from ROOT TTrees in order (numbers, counted arrays, std::vector), basket by basket";
    type Params = RootSourceParams;

    fn build(p: RootSourceParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let mut files: Vec<InputFile> = Vec::new();
        let mut schema: Option<SchemaRef> = None;
        let mut bad = BadFiles::new(p.on_bad_file);
        for path in expand(&p.files)? {
            let first = schema.as_ref().map(|s| (s, files[0].tree.path()));
            let opened = open_file(&path, &p, first);
            let Some((file, found)) = bad.check(&path, opened)? else {
                continue;
            };
            schema.get_or_insert(found);
            files.push(file);
        }
        let schema = schema.ok_or_else(|| bad.none_left())?;
        Ok(RootSource {
            end: files.len(),
            files,
            skipped: bad.skipped,
            schema,
            file: 0,
            next: 0,
        })
    }
}

impl Source for RootSource {
    fn schema(&self) -> SchemaRef {
        self.schema.clone()
    }

    fn total_events(&self) -> Option<u64> {
        Some(
            self.files[self.file..self.end]
                .iter()
                .map(|f| f.tree.entries())
                .sum(),
        )
    }

    fn skipped_files(&self) -> Vec<SkippedFile> {
        self.skipped.clone()
    }

    /// Each file.
    fn parts(&self) -> Option<Vec<u64>> {
        Some(self.files.iter().map(|f| f.tree.entries()).collect())
    }

    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        (self.file, self.next, self.end) = (parts.start, 0, parts.end);
        Ok(())
    }

    fn origin(&self) -> String {
        origin(self.files.iter().map(|f| f.tree.path()))
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        while self.file < self.end {
            let (part, file) = (self.file, &self.files[self.file]);
            let left = file.tree.entries() - self.next;
            if left == 0 {
                self.file += 1;
                self.next = 0;
                continue;
            }
            let end = file
                .tree
                .batch_end(&file.columns, self.next, max_rows as u64);
            let rows = (end - self.next) as usize;
            let (tree, columns, start) = (file.tree.clone(), file.columns.clone(), self.next);
            self.next += rows as u64;
            let name: Arc<str> = file.tree.path().display().to_string().into();
            let batch = PendingBatch::deferred(rows, move || {
                tree.read(&columns, start, rows).map_err(ModuleError::batch)
            });
            return Ok(Some(batch.in_part(part).from_input(name, Some(start))));
        }
        Ok(None)
    }
}

#[cfg(test)]
pub(crate) mod tests;
