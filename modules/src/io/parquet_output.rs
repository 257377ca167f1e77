//! `ParquetOutput`: writes the selected events to a zstd-compressed Parquet file, or to one
//! file per value of a string column (`file = "ntuple/{process}.parquet"`), the layout a
//! samples file reads (one set of files per process).
//!
//! Files are written under a hidden temporary name and renamed when the job ends well, so a
//! crash or an error never leaves a truncated file that looks complete.

use hh4b_framework::arrow::array::{Array, AsArray, BooleanArray, RecordBatch};
use hh4b_framework::arrow::compute::filter_record_batch;
use hh4b_framework::arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use hh4b_framework::atomic_file::AtomicFile;
use hh4b_framework::{BuildContext, Configurable, ModuleError, Output};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Parameters of [`ParquetOutput`] (the framework adds `select_events` and `columns`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParquetOutputParams {
    /// Output file, relative to the run's output directory. With a `{column}` placeholder
    /// (`ntuple/{process}.parquet`), one file per value of that string column, which is then
    /// not written (every row of a file has the value its name says).
    pub file: String,
    /// zstd compression level (1 fastest .. 22 smallest).
    #[serde(default = "default_level")]
    pub zstd_level: i32,
    /// Events per row group.
    #[serde(default = "default_row_group")]
    pub row_group_size: usize,
    /// Drop this prefix from column names in the file (`fit.` writes `fit.m1` as `m1`).
    #[serde(default)]
    pub strip_prefix: Option<String>,
}

fn default_level() -> i32 {
    3
}

fn default_row_group() -> usize {
    8192
}

/// Writes events to one Parquet file, or one per value of the split column.
pub struct ParquetOutput {
    path: PathBuf,
    /// The run's output directory (a merge's files are relative to it).
    out_dir: PathBuf,
    properties: WriterProperties,
    strip_prefix: Option<String>,
    /// The `{column}` of the file name, when the output is split.
    split_by: Option<String>,
    /// The schema as written (renamed, the split column removed).
    written: Option<SchemaRef>,
    /// One writer per file, in the order the files were started.
    writers: Vec<FileWriter>,
    row_group_size: usize,
    opened: bool,
}

/// One file being written, and the events not written to it yet.
///
/// Events go to the Parquet writer a whole row group at a time, so the file's layout (row
/// groups, pages) depends only on its rows, not on how they arrived in batches: a merge of
/// shards (`hh4b merge`) writes the same bytes as the unsharded job.
struct FileWriter {
    path: PathBuf,
    schema: SchemaRef,
    writer: ArrowWriter<AtomicFile>,
    pending: Vec<RecordBatch>,
    pending_rows: usize,
}

impl FileWriter {
    /// Takes in `batch`; writes every complete row group of `size` events.
    fn write(&mut self, batch: &RecordBatch, size: usize) -> Result<(), ModuleError> {
        if batch.num_rows() == 0 {
            return Ok(());
        }
        self.pending.push(batch.clone());
        self.pending_rows += batch.num_rows();
        while self.pending_rows >= size {
            let all = self.take_pending()?;
            self.write_now(&all.slice(0, size))?;
            let rest = all.slice(size, all.num_rows() - size);
            if rest.num_rows() > 0 {
                self.pending_rows = rest.num_rows();
                self.pending.push(rest);
            }
        }
        Ok(())
    }

    /// The pending events as one batch (and none left pending).
    fn take_pending(&mut self) -> Result<RecordBatch, ModuleError> {
        let schema = self.schema.clone();
        let all = hh4b_framework::arrow::compute::concat_batches(&schema, &self.pending)
            .map_err(|e| ModuleError::batch(format!("{}: {e}", self.path.display())))?;
        self.pending.clear();
        self.pending_rows = 0;
        Ok(all)
    }

    fn write_now(&mut self, batch: &RecordBatch) -> Result<(), ModuleError> {
        self.writer
            .write(batch)
            .map_err(|e| writer_error(&self.path, e))
    }

    /// Writes what is pending and the footer; the file still has its temporary name.
    fn finish(mut self) -> Result<(PathBuf, AtomicFile), ModuleError> {
        if self.pending_rows > 0 {
            let rest = self.take_pending()?;
            self.write_now(&rest)?;
        }
        let file = self
            .writer
            .into_inner()
            .map_err(|e| writer_error(&self.path, e))?;
        Ok((self.path, file))
    }
}

/// The column named by a `{column}` placeholder of `file`, if any.
fn split_column(file: &str) -> Result<Option<String>, ModuleError> {
    let Some(start) = file.find('{') else {
        return Ok(None);
    };
    let end = file[start..]
        .find('}')
        .map(|e| start + e)
        .ok_or_else(|| ModuleError::config(format!("file '{file}': '{{' without '}}'")))?;
    let column = &file[start + 1..end];
    if column.is_empty() || file[end + 1..].contains('{') {
        return Err(ModuleError::config(format!(
            "file '{file}': at most one {{column}} placeholder, naming a column"
        )));
    }
    Ok(Some(column.to_string()))
}

impl Configurable for ParquetOutput {
    const TYPE: &'static str = "ParquetOutput";
    const SUMMARY: &'static str = "Writes the selected events and columns to a zstd Parquet file (renamed into place at the end)";
    type Params = ParquetOutputParams;

    fn build(p: ParquetOutputParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.file.is_empty() || std::path::Path::new(&p.file).is_absolute() {
            return Err(ModuleError::config(
                "file must be a relative path inside the output directory",
            ));
        }
        let level = ZstdLevel::try_new(p.zstd_level)
            .map_err(|e| ModuleError::config(format!("zstd_level: {e}")))?;
        if p.row_group_size == 0 {
            return Err(ModuleError::config("row_group_size must be at least 1"));
        }
        let properties = WriterProperties::builder()
            .set_compression(Compression::ZSTD(level))
            .set_max_row_group_row_count(Some(p.row_group_size))
            .build();
        Ok(ParquetOutput {
            split_by: split_column(&p.file)?,
            path: ctx.output_path(&p.file),
            out_dir: ctx.out_dir.clone(),
            properties,
            strip_prefix: p.strip_prefix,
            written: None,
            writers: Vec::new(),
            row_group_size: p.row_group_size,
            opened: false,
        })
    }
}

impl ParquetOutput {
    fn fail(&self, e: impl std::fmt::Display) -> ModuleError {
        ModuleError::batch(format!("{}: {e}", self.path.display()))
    }

    /// The file for one value of the split column.
    fn split_path(&self, column: &str, value: &str) -> Result<PathBuf, ModuleError> {
        let safe = !value.is_empty()
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            && !value.starts_with('.');
        if !safe {
            return Err(self.fail(format!(
                "'{column}' value '{value}' cannot be part of a file name (letters, digits, _ - . only)"
            )));
        }
        let template = self.path.to_string_lossy();
        Ok(PathBuf::from(
            template.replace(&format!("{{{column}}}"), value),
        ))
    }

    /// Writes `batch` (already in the written schema) to the file at `path`, starting it if new.
    fn write_to(&mut self, path: PathBuf, batch: &RecordBatch) -> Result<(), ModuleError> {
        let k = match self.writers.iter().position(|w| w.path == path) {
            Some(k) => k,
            None => {
                let fail = |e: &dyn std::fmt::Display| {
                    ModuleError::batch(format!("{}: {e}", path.display()))
                };
                if let Some(dir) = path.parent() {
                    std::fs::create_dir_all(dir).map_err(|e| fail(&e))?;
                }
                let file = AtomicFile::create(&path).map_err(|e| fail(&e))?;
                let writer =
                    ArrowWriter::try_new(file, batch.schema(), Some(self.properties.clone()))
                        .map_err(|e| fail(&e))?;
                self.writers.push(FileWriter {
                    path,
                    schema: batch.schema(),
                    writer,
                    pending: Vec::new(),
                    pending_rows: 0,
                });
                self.writers.len() - 1
            }
        };
        self.writers[k].write(batch, self.row_group_size)
    }

    /// Whether `path` is a file this output writes: its file, or one of its split files.
    fn writes(&self, path: &Path) -> bool {
        let template = self.path.to_string_lossy();
        let Some(column) = &self.split_by else {
            return path == self.path;
        };
        let placeholder = format!("{{{column}}}");
        let (head, tail) = template
            .split_once(placeholder.as_str())
            .unwrap_or((&template, ""));
        let path = path.to_string_lossy();
        path.len() > head.len() + tail.len() && path.starts_with(head) && path.ends_with(tail)
    }
}

/// A writer's error naming the file; an I/O error (a full disk) is said as the system says it,
/// without the `External:` that the Parquet writer wraps it in.
fn writer_error(path: &std::path::Path, e: parquet::errors::ParquetError) -> ModuleError {
    match e {
        parquet::errors::ParquetError::External(inner) => {
            ModuleError::batch(format!("{}: {inner}", path.display()))
        }
        other => ModuleError::batch(format!("{}: {other}", path.display())),
    }
}

impl Output for ParquetOutput {
    fn open(&mut self, schema: SchemaRef) -> Result<(), ModuleError> {
        let mut fields: Vec<Field> = schema.fields().iter().map(|f| f.as_ref().clone()).collect();
        if let Some(column) = &self.split_by {
            let i = fields
                .iter()
                .position(|f| f.name() == column)
                .ok_or_else(|| {
                    self.fail(format!(
                        "the file name splits by '{column}', which is not among the written columns"
                    ))
                })?;
            if fields[i].data_type() != &DataType::Utf8 {
                return Err(self.fail(format!(
                    "the file name splits by '{column}', which is {}, not a string",
                    fields[i].data_type()
                )));
            }
            fields.remove(i);
        }
        if let Some(prefix) = &self.strip_prefix {
            for f in fields.iter_mut() {
                let name = f.name().strip_prefix(prefix.as_str()).unwrap_or(f.name());
                *f = f.clone().with_name(name);
            }
            for (i, f) in fields.iter().enumerate() {
                if fields[..i].iter().any(|g| g.name() == f.name()) {
                    return Err(self.fail(format!(
                        "two columns are called '{}' once '{prefix}' is stripped",
                        f.name()
                    )));
                }
            }
        }
        let written = Arc::new(Schema::new(fields));
        self.written = Some(written.clone());
        self.opened = true;
        if self.split_by.is_none() {
            // One file, written even when no event is selected.
            let empty = RecordBatch::new_empty(written);
            self.write_to(self.path.clone(), &empty)?;
        }
        Ok(())
    }

    fn write(&mut self, batch: &RecordBatch) -> Result<(), ModuleError> {
        let Some(schema) = self.written.clone() else {
            return Err(self.fail("written before it was opened"));
        };
        let Some(column) = self.split_by.clone() else {
            let out =
                RecordBatch::try_new(schema, batch.columns().to_vec()).map_err(|e| self.fail(e))?;
            return self.write_to(self.path.clone(), &out);
        };
        let i = batch.schema().index_of(&column).map_err(|e| self.fail(e))?;
        let values = batch.column(i).as_string::<i32>();
        if let Some(row) = (0..values.len()).find(|&r| values.is_null(r)) {
            return Err(self.fail(format!("'{column}' is null in row {row} of a batch")));
        }
        let mut columns = batch.columns().to_vec();
        columns.remove(i);
        let rest = RecordBatch::try_new(schema, columns).map_err(|e| self.fail(e))?;
        // Rows keep their order within each file.
        let mut seen: Vec<&str> = Vec::new();
        for r in 0..values.len() {
            if !seen.contains(&values.value(r)) {
                seen.push(values.value(r));
            }
        }
        for value in seen {
            let mask: BooleanArray = (0..values.len())
                .map(|r| Some(values.value(r) == value))
                .collect();
            let part = filter_record_batch(&rest, &mask).map_err(|e| self.fail(e))?;
            let path = self.split_path(&column, value)?;
            self.write_to(path, &part)?;
        }
        Ok(())
    }

    fn commit(&mut self) -> Result<Vec<PathBuf>, ModuleError> {
        if !self.opened {
            return Err(self.fail("committed before it was opened"));
        }
        // Every file is finished before any takes its name, so that a failure leaves none.
        let mut files = Vec::with_capacity(self.writers.len());
        for writer in self.writers.drain(..) {
            files.push(writer.finish()?);
        }
        files
            .into_iter()
            .map(|(path, file)| {
                file.commit()
                    .map_err(|e| ModuleError::batch(format!("{}: {e}", path.display())))
            })
            .collect()
    }

    fn abort(&mut self) {
        // Dropping the writers drops the temporary files.
        self.writers.clear();
    }

    fn append_shard_file(&mut self, file: &Path, relative: &Path) -> Result<(), ModuleError> {
        let path = self.out_dir.join(relative);
        if !self.writes(&path) {
            return Err(self.fail(format!("{} was not written by this output", file.display())));
        }
        let Some(schema) = self.written.clone() else {
            return Err(self.fail("merged into before it was opened"));
        };
        let fail =
            |e: &dyn std::fmt::Display| ModuleError::batch(format!("{}: {e}", file.display()));
        let handle = std::fs::File::open(file).map_err(|e| fail(&e))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(handle)
            .map_err(|e| fail(&e))?
            .build()
            .map_err(|e| fail(&e))?;
        for batch in reader {
            let batch = batch.map_err(|e| fail(&e))?;
            if batch.schema().fields() != schema.fields() {
                return Err(fail(&"its columns are not those this output writes"));
            }
            self.write_to(path.clone(), &batch)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::{ArrayRef, Int64Array, StringArray};
    use hh4b_framework::arrow::datatypes::Int64Type;
    use hh4b_framework::harness::{configure_in, context};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use std::path::Path;

    fn batch(process: &[&str], event: &[i64]) -> RecordBatch {
        RecordBatch::try_from_iter([
            (
                "event",
                Arc::new(Int64Array::from(event.to_vec())) as ArrayRef,
            ),
            (
                "process",
                Arc::new(StringArray::from(process.to_vec())) as ArrayRef,
            ),
        ])
        .unwrap()
    }

    fn output(dir: &Path, params: &str) -> ParquetOutput {
        configure_in(params, &context(dir)).unwrap()
    }

    /// The column names and `event` values of a written file.
    fn read(path: &Path) -> (Vec<String>, Vec<i64>) {
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
        let names = builder
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let mut events = Vec::new();
        for b in builder.build().unwrap() {
            events.extend(b.unwrap().column(0).as_primitive::<Int64Type>().values());
        }
        (names, events)
    }

    #[test]
    fn one_file_per_process_in_row_order_without_the_split_column() {
        let dir = tempfile::tempdir().unwrap();
        let mut out = output(dir.path(), "file = 'ntuple/{process}.parquet'");
        out.open(batch(&[], &[]).schema()).unwrap();
        out.write(&batch(&["hh4b", "qcd", "hh4b"], &[0, 10, 1]))
            .unwrap();
        out.write(&batch(&["qcd", "qcd"], &[11, 12])).unwrap();
        // Nothing under its final name before the commit.
        assert!(!dir.path().join("ntuple/hh4b.parquet").exists());
        let files = out.commit().unwrap();
        assert_eq!(files.len(), 2);
        let hh = read(&dir.path().join("ntuple/hh4b.parquet"));
        assert_eq!(hh, (vec!["event".to_string()], vec![0, 1]));
        let qcd = read(&dir.path().join("ntuple/qcd.parquet"));
        assert_eq!(qcd.1, [10, 11, 12]);
    }

    #[test]
    fn one_file_is_written_even_when_empty() {
        let dir = tempfile::tempdir().unwrap();
        let mut out = output(dir.path(), "file = 'skim.parquet'");
        out.open(batch(&[], &[]).schema()).unwrap();
        out.commit().unwrap();
        let (names, events) = read(&dir.path().join("skim.parquet"));
        assert_eq!((names.len(), events.len()), (2, 0));
    }

    #[test]
    fn split_mistakes_name_the_column_or_value() {
        let dir = tempfile::tempdir().unwrap();
        let mut out = output(dir.path(), "file = 'n/{sample}.parquet'");
        let e = out.open(batch(&[], &[]).schema()).unwrap_err().to_string();
        assert!(
            e.contains("splits by 'sample', which is not among the written columns"),
            "{e}"
        );
        let mut out = output(dir.path(), "file = 'n/{event}.parquet'");
        let e = out.open(batch(&[], &[]).schema()).unwrap_err().to_string();
        assert!(e.contains("which is Int64, not a string"), "{e}");
        let mut out = output(dir.path(), "file = 'n/{process}.parquet'");
        out.open(batch(&[], &[]).schema()).unwrap();
        let e = out.write(&batch(&["../x"], &[0])).unwrap_err().to_string();
        assert!(
            e.contains("'process' value '../x' cannot be part of a file name"),
            "{e}"
        );
        out.abort();
        assert!(!dir.path().join("n").join("..x.parquet").exists());
        let e = configure_in::<ParquetOutput>("file = 'n/{a}{b}.parquet'", &context(dir.path()))
            .err()
            .unwrap();
        assert!(e[0].contains("at most one {column} placeholder"), "{e:?}");
    }
}
