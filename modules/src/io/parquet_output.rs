//! `ParquetOutput`: writes the selected events to a zstd-compressed Parquet file.
//!
//! The file is written under a hidden temporary name and renamed when the job ends well, so
//! a crash or an error never leaves a truncated file that looks complete.

use hh4b_framework::arrow::array::RecordBatch;
use hh4b_framework::arrow::datatypes::{Field, Schema, SchemaRef};
use hh4b_framework::atomic_file::AtomicFile;
use hh4b_framework::{BuildContext, Configurable, ModuleError, Output};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of [`ParquetOutput`] (the framework adds `select_events` and `columns`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParquetOutputParams {
    /// Output file, relative to the run's output directory.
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

/// Writes events to one Parquet file.
pub struct ParquetOutput {
    path: PathBuf,
    properties: WriterProperties,
    strip_prefix: Option<String>,
    /// The schema as written, when columns are renamed.
    renamed: Option<SchemaRef>,
    writer: Option<ArrowWriter<AtomicFile>>,
}

impl Configurable for ParquetOutput {
    const TYPE: &'static str = "ParquetOutput";
    const SUMMARY: &'static str = "Writes the selected events and columns to a zstd Parquet file (renamed into place at the end)";
    type Params = ParquetOutputParams;

    fn build(p: ParquetOutputParams, ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.file.is_empty() || std::path::Path::new(&p.file).is_absolute() {
            return Err(ModuleError::batch(
                "file must be a relative path inside the output directory",
            ));
        }
        let level = ZstdLevel::try_new(p.zstd_level)
            .map_err(|e| ModuleError::batch(format!("zstd_level: {e}")))?;
        if p.row_group_size == 0 {
            return Err(ModuleError::batch("row_group_size must be at least 1"));
        }
        let properties = WriterProperties::builder()
            .set_compression(Compression::ZSTD(level))
            .set_max_row_group_row_count(Some(p.row_group_size))
            .build();
        Ok(ParquetOutput {
            path: ctx.output_path(&p.file),
            properties,
            strip_prefix: p.strip_prefix,
            renamed: None,
            writer: None,
        })
    }
}

impl ParquetOutput {
    fn fail(&self, e: impl std::fmt::Display) -> ModuleError {
        ModuleError::batch(format!("{}: {e}", self.path.display()))
    }
}

impl Output for ParquetOutput {
    fn open(&mut self, schema: SchemaRef) -> Result<(), ModuleError> {
        let schema = match &self.strip_prefix {
            None => schema,
            Some(prefix) => {
                let fields: Vec<Field> = schema
                    .fields()
                    .iter()
                    .map(|f| {
                        f.as_ref()
                            .clone()
                            .with_name(f.name().strip_prefix(prefix.as_str()).unwrap_or(f.name()))
                    })
                    .collect();
                for (i, f) in fields.iter().enumerate() {
                    if fields[..i].iter().any(|g| g.name() == f.name()) {
                        return Err(self.fail(format!(
                            "two columns are called '{}' once '{prefix}' is stripped",
                            f.name()
                        )));
                    }
                }
                let renamed = Arc::new(Schema::new(fields));
                self.renamed = Some(renamed.clone());
                renamed
            }
        };
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| self.fail(e))?;
        }
        let file = AtomicFile::create(&self.path).map_err(|e| self.fail(e))?;
        let writer = ArrowWriter::try_new(file, schema, Some(self.properties.clone()))
            .map_err(|e| self.fail(e))?;
        self.writer = Some(writer);
        Ok(())
    }

    fn write(&mut self, batch: &RecordBatch) -> Result<(), ModuleError> {
        let renamed = match &self.renamed {
            Some(schema) => Some(
                RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
                    .map_err(|e| self.fail(e))?,
            ),
            None => None,
        };
        let result = match &mut self.writer {
            Some(w) => w.write(renamed.as_ref().unwrap_or(batch)),
            None => return Err(self.fail("written before it was opened")),
        };
        result.map_err(|e| self.fail(e))
    }

    fn commit(&mut self) -> Result<Vec<PathBuf>, ModuleError> {
        let writer = self
            .writer
            .take()
            .ok_or_else(|| self.fail("committed before it was opened"))?;
        let file = writer.into_inner().map_err(|e| self.fail(e))?;
        let path = file.commit().map_err(|e| self.fail(e))?;
        Ok(vec![path])
    }

    fn abort(&mut self) {
        // Dropping the writer drops the temporary file.
        self.writer = None;
    }
}
