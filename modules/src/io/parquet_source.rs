//! `ParquetSource`: events from Parquet files, streamed row group by row group.
//!
//! Footers are read when the job is built (so a truncated file, a missing column or files
//! with different schemas are reported before the first event). Each batch is a slice of one
//! row group, decoded by whichever worker picks it up, so decoding runs on all threads.

use super::inputs::{BadFiles, OnBadFile, check_same, expand, origin};
use hh4b_framework::arrow::array::RecordBatch;
use hh4b_framework::arrow::datatypes::{Schema, SchemaRef};
use hh4b_framework::error::did_you_mean;
use hh4b_framework::panic_guard::quietly;
use hh4b_framework::report::SkippedFile;
use hh4b_framework::{BuildContext, Configurable, ModuleError, PendingBatch, Source};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReaderBuilder, RowSelection,
    RowSelector,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of [`ParquetSource`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParquetSourceParams {
    /// Input files or glob patterns, read in the order given (the matches of a glob sorted by name).
    #[schemars(extend("x-path" = true))]
    pub files: Vec<String>,
    /// Columns to read; all when omitted.
    #[serde(default)]
    pub columns: Option<Vec<String>>,
    /// A file that cannot be opened or decoded: "fail" (the default) or "skip" (named in the
    /// TrigReport's `skipped_files`).
    #[serde(default)]
    pub on_bad_file: OnBadFile,
}

/// One opened input file.
struct InputFile {
    path: PathBuf,
    /// The path as errors name it.
    name: Arc<str>,
    metadata: ArrowReaderMetadata,
    projection: ProjectionMask,
}

/// One row group of one file.
#[derive(Debug, Clone, Copy)]
struct Group {
    file: usize,
    index: usize,
    rows: usize,
    /// Its first row's number in the file.
    first_row: u64,
}

/// Reads events from Parquet files in order.
pub struct ParquetSource {
    files: Vec<Arc<InputFile>>,
    schema: SchemaRef,
    /// Every row group of every file, in order: the parts.
    groups: Vec<Group>,
    /// Position: the part, and its first row not yet handed out.
    group: usize,
    offset: usize,
    /// One past the last part to read.
    end: usize,
    /// Files left out (`on_bad_file = "skip"`).
    skipped: Vec<SkippedFile>,
}

impl Configurable for ParquetSource {
    const TYPE: &'static str = "ParquetSource";
    const SUMMARY: &'static str =
        "Reads events from Parquet files in order, streaming row group by row group";
    type Params = ParquetSourceParams;

    fn build(p: ParquetSourceParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let paths = expand(&p.files)?;
        let mut files: Vec<Arc<InputFile>> = Vec::new();
        let mut schema: Option<SchemaRef> = None;
        let mut bad = BadFiles::new(p.on_bad_file);
        for path in paths {
            let opened = open(path.clone(), p.columns.as_deref()).and_then(|(file, found)| {
                if let Some(first) = &schema {
                    check_same(first, &files[0].path, &found, &file.path)?;
                }
                Ok((file, found))
            });
            let Some((file, found)) = bad.check(&path, opened)? else {
                continue;
            };
            schema.get_or_insert(found);
            files.push(Arc::new(file));
        }
        let schema = schema.ok_or_else(|| bad.none_left())?;
        let mut groups = Vec::new();
        for (file, input) in files.iter().enumerate() {
            let mut first_row = 0;
            for (index, group) in input.metadata.metadata().row_groups().iter().enumerate() {
                let rows = group.num_rows() as usize;
                groups.push(Group {
                    file,
                    index,
                    rows,
                    first_row,
                });
                first_row += rows as u64;
            }
        }
        Ok(ParquetSource {
            files,
            schema,
            end: groups.len(),
            groups,
            skipped: bad.skipped,
            group: 0,
            offset: 0,
        })
    }
}

fn open(path: PathBuf, columns: Option<&[String]>) -> Result<(InputFile, SchemaRef), ModuleError> {
    let name = path.display().to_string();
    let file =
        File::open(&path).map_err(|e| ModuleError::batch(format!("cannot open {name}: {e}")))?;
    let metadata = quietly(|| ArrowReaderMetadata::load(&file, ArrowReaderOptions::new()))
        .map_err(|()| ModuleError::batch(format!("{name} is not a readable Parquet file")))?
        .map_err(|e| ModuleError::batch(format!("{name} is not a readable Parquet file: {e}")))?;
    let full = metadata.schema().clone();
    let indices: Vec<usize> = match columns {
        None => (0..full.fields().len()).collect(),
        Some(names) => {
            let mut idx = Vec::new();
            for c in names {
                match full.index_of(c) {
                    Ok(i) => idx.push(i),
                    Err(_) => {
                        return Err(ModuleError::batch(format!(
                            "{name} has no column '{c}'{}",
                            did_you_mean(c, full.fields().iter().map(|f| f.name().as_str()))
                        )));
                    }
                }
            }
            idx.sort_unstable();
            idx
        }
    };
    let projection = ProjectionMask::roots(metadata.parquet_schema(), indices.iter().copied());
    let schema = Arc::new(Schema::new(
        indices
            .iter()
            .map(|&i| full.field(i).clone())
            .collect::<Vec<_>>(),
    ));
    Ok((
        InputFile {
            name: name.as_str().into(),
            path,
            metadata,
            projection,
        },
        schema,
    ))
}

/// Decodes rows `offset .. offset + rows` of one row group.
fn decode(
    file: &InputFile,
    row_group: usize,
    offset: usize,
    rows: usize,
) -> Result<RecordBatch, ModuleError> {
    let name = file.path.display();
    let fail = |e: &dyn std::fmt::Display| {
        ModuleError::batch(format!("{name}, row group {row_group}: {e}"))
    };
    let handle = File::open(&file.path).map_err(|e| fail(&e))?;
    let selection = RowSelection::from(vec![RowSelector::skip(offset), RowSelector::select(rows)]);
    let reader = ParquetRecordBatchReaderBuilder::new_with_metadata(handle, file.metadata.clone())
        .with_projection(file.projection.clone())
        .with_row_groups(vec![row_group])
        .with_row_selection(selection)
        .with_batch_size(rows)
        .build()
        .map_err(|e| fail(&e))?;
    // The parquet crate panics on some corrupt pages and column metadata.
    let mut batches = quietly(|| reader.collect::<Result<Vec<_>, _>>())
        .map_err(|()| fail(&"the Parquet reader failed on corrupt data"))?
        .map_err(|e| fail(&e))?;
    if batches.len() == 1 {
        if let Some(batch) = batches.pop() {
            return Ok(batch);
        }
    }
    let schema = batches
        .first()
        .map(|b| b.schema())
        .ok_or_else(|| fail(&"no rows decoded"))?;
    hh4b_framework::arrow::compute::concat_batches(&schema, &batches).map_err(|e| fail(&e))
}

impl Source for ParquetSource {
    fn schema(&self) -> SchemaRef {
        self.schema.clone()
    }

    fn total_events(&self) -> Option<u64> {
        Some(
            self.groups[self.group..self.end]
                .iter()
                .map(|g| g.rows as u64)
                .sum(),
        )
    }

    fn origin(&self) -> String {
        origin(self.files.iter().map(|f| f.path.as_path()))
    }

    fn skipped_files(&self) -> Vec<SkippedFile> {
        self.skipped.clone()
    }

    /// Each row group of each file.
    fn parts(&self) -> Option<Vec<u64>> {
        Some(self.groups.iter().map(|g| g.rows as u64).collect())
    }

    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        (self.group, self.offset, self.end) = (parts.start, 0, parts.end);
        Ok(())
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        while self.group < self.end {
            let g = self.groups[self.group];
            let left = g.rows - self.offset;
            if left == 0 {
                self.group += 1;
                self.offset = 0;
                continue;
            }
            let rows = left.min(max_rows);
            let (file, offset, part) = (self.files[g.file].clone(), self.offset, self.group);
            self.offset += rows;
            let name = file.name.clone();
            let batch = PendingBatch::deferred(rows, move || decode(&file, g.index, offset, rows));
            let first_row = g.first_row + offset as u64;
            return Ok(Some(batch.in_part(part).from_input(name, Some(first_row))));
        }
        Ok(None)
    }
}
