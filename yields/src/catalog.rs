//! A DataFusion session over ntuple Parquet files: plain tables from files, directories or
//! globs, and — from a samples file — one table per sample plus the `events` view of all of
//! them with `process`, `is_signal` and `weight` columns, and a `samples` table.
//!
//! DataFusion is asynchronous; the catalog owns a small runtime and blocks on it, so callers
//! (the command line, the end of a job) stay synchronous.

use crate::error::{Result, YieldsError};
use crate::event_weight::event_weight;
use crate::samples::{SampleKind, SampleSet};
use datafusion::arrow::array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array,
};
use datafusion::arrow::datatypes::SchemaRef;
use datafusion::dataframe::DataFrame;
use datafusion::prelude::{Expr, ParquetReadOptions, SessionConfig, SessionContext, ident, lit};
use std::path::PathBuf;
use std::sync::Arc;

/// Stack of the threads that plan and run a query. DataFusion's passes recurse once per level
/// of an expression, and its planning crates are built at opt-level 0 (Cargo.toml), whose
/// frames are large: a WHERE of 2 000 ANDed terms overflowed the main thread's 8 MB. The
/// pages are only touched as deep as a query goes.
const QUERY_STACK_BYTES: usize = 256 << 20;

/// The columns the `events` view adds to every sample's own.
pub const ADDED_COLUMNS: [&str; 3] = ["process", "is_signal", "weight"];

/// A query's result: its schema (kept even when no row comes back) and its batches.
#[derive(Debug, Clone)]
pub struct QueryResult {
    /// The result's columns.
    pub schema: SchemaRef,
    /// The rows, in DataFusion's batches.
    pub batches: Vec<RecordBatch>,
}

impl QueryResult {
    /// Number of rows.
    pub fn num_rows(&self) -> usize {
        self.batches.iter().map(RecordBatch::num_rows).sum()
    }
}

/// A SQL session with the analysis's functions and the registered ntuples.
pub struct Catalog {
    ctx: SessionContext,
    runtime: tokio::runtime::Runtime,
    tables: Vec<(String, Vec<PathBuf>)>,
}

impl Catalog {
    /// A session running queries on `threads` threads (0 = one per core).
    pub fn new(threads: usize) -> Result<Catalog> {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(threads)
            .thread_stack_size(QUERY_STACK_BYTES)
            .build()
            .map_err(|e| YieldsError::Output(format!("cannot start the query runtime: {e}")))?;
        let config = SessionConfig::new().with_target_partitions(threads);
        let ctx = SessionContext::new_with_config(config);
        crate::udf::register(&ctx);
        Ok(Catalog {
            ctx,
            runtime,
            tables: Vec::new(),
        })
    }

    /// The tables registered so far with their files.
    pub fn tables(&self) -> &[(String, Vec<PathBuf>)] {
        &self.tables
    }

    /// Registers the Parquet files matched by `patterns` (files, directories of `*.parquet`,
    /// or globs) as table `name`.
    pub fn register_files(&mut self, name: &str, patterns: &[String]) -> Result<()> {
        let df = self.read(name, patterns)?;
        self.register(name, df)
    }

    /// Registers every sample of `set` as a table of its name, the `events` view (the columns
    /// all samples share, then `process`, `is_signal`, `weight` = σ·BR·L/N_gen, times the
    /// event weight column where the sample names one), and the `samples` table.
    pub fn register_samples(&mut self, set: &SampleSet) -> Result<()> {
        let mut frames = Vec::new();
        for sample in &set.samples {
            let input = |message: String| YieldsError::Input {
                table: sample.name.clone(),
                message,
            };
            let df = self.read(&sample.name, &set.patterns(sample)?)?;
            let own: Vec<String> = df
                .schema()
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect();
            if let Some(clash) = ADDED_COLUMNS.iter().find(|c| own.iter().any(|o| o == *c)) {
                return Err(input(format!(
                    "its files already have a column '{clash}', which the events view adds; \
                     rename it in the job's output (or name it as event_weight)"
                )));
            }
            let unit = lit(sample.weight(set.luminosity_fb));
            let weight = match &sample.event_weight {
                None => unit,
                Some(column) => match df.schema().field_with_unqualified_name(column) {
                    Ok(field) => {
                        unit * event_weight(&sample.name, column, field.data_type())
                            .map_err(input)?
                    }
                    Err(_) => {
                        return Err(input(format!(
                            "event_weight column '{column}' is not in its files"
                        )));
                    }
                },
            };
            let mut columns: Vec<Expr> = own.iter().map(ident).collect();
            columns.push(lit(sample.name.clone()).alias("process"));
            columns.push(lit(sample.kind == SampleKind::Signal).alias("is_signal"));
            columns.push(weight.alias("weight"));
            let df = df.select(columns).map_err(|e| input(e.to_string()))?;
            self.register(&sample.name, df.clone())?;
            frames.push((own, df));
        }
        let shared: Vec<String> = frames[0]
            .0
            .iter()
            .filter(|c| frames.iter().all(|(own, _)| own.contains(c)))
            .cloned()
            .chain(ADDED_COLUMNS.iter().map(|c| c.to_string()))
            .collect();
        let mut events: Option<DataFrame> = None;
        for (_, df) in frames {
            let projected = df
                .select(shared.iter().map(ident).collect::<Vec<_>>())
                .map_err(|e| self.input_error("events", e))?;
            events = Some(match events {
                None => projected,
                Some(all) => all
                    .union(projected)
                    .map_err(|e| self.input_error("events", e))?,
            });
        }
        if let Some(events) = events {
            self.register("events", events)?;
        }
        self.register_sample_table(set)
    }

    /// Runs one SQL statement; `name` labels it in errors.
    pub fn sql(&self, name: &str, query: &str) -> Result<QueryResult> {
        let fail = |e: datafusion::error::DataFusionError| YieldsError::Query {
            query: name.to_string(),
            message: e.to_string(),
        };
        let run = || {
            self.runtime.block_on(async {
                let df = self.ctx.sql(query).await.map_err(fail)?;
                let schema: SchemaRef = Arc::new(df.schema().as_arrow().clone());
                let batches = df.collect().await.map_err(fail)?;
                Ok(QueryResult { schema, batches })
            })
        };
        // Planned on a thread of its own, whose stack does not depend on the caller's.
        std::thread::scope(|scope| {
            let planner = std::thread::Builder::new()
                .name("hh4b-query".into())
                .stack_size(QUERY_STACK_BYTES)
                .spawn_scoped(scope, run)
                .map_err(|e| YieldsError::Query {
                    query: name.to_string(),
                    message: format!("cannot start the query's thread: {e}"),
                })?;
            planner
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        })
    }

    fn input_error(&self, table: &str, e: impl std::fmt::Display) -> YieldsError {
        YieldsError::Input {
            table: table.to_string(),
            message: e.to_string(),
        }
    }

    fn read(&mut self, table: &str, patterns: &[String]) -> Result<DataFrame> {
        let files = expand(table, patterns)?;
        let paths: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        let df = self
            .runtime
            .block_on(self.ctx.read_parquet(paths, ParquetReadOptions::default()))
            .map_err(|e| {
                self.input_error(table, format!("cannot read {}: {e}", describe(&files)))
            })?;
        self.tables.push((table.to_string(), files));
        Ok(df)
    }

    fn register(&self, name: &str, df: DataFrame) -> Result<()> {
        self.ctx
            .register_table(name, df.into_view())
            .map(|_| ())
            .map_err(|e| self.input_error(name, e))
    }

    fn register_sample_table(&self, set: &SampleSet) -> Result<()> {
        let s = &set.samples;
        let strings = |f: fn(&crate::samples::Sample) -> Option<String>| -> ArrayRef {
            Arc::new(s.iter().map(f).collect::<StringArray>())
        };
        let floats = |f: &dyn Fn(&crate::samples::Sample) -> Option<f64>| -> ArrayRef {
            Arc::new(s.iter().map(f).collect::<Float64Array>())
        };
        let batch = RecordBatch::try_from_iter([
            ("name", strings(|x| Some(x.name.clone()))),
            (
                "is_signal",
                Arc::new(
                    s.iter()
                        .map(|x| Some(x.kind == SampleKind::Signal))
                        .collect::<BooleanArray>(),
                ) as ArrayRef,
            ),
            ("xsec_pb", floats(&|x| Some(x.xsec_pb))),
            ("br", floats(&|x| Some(x.br))),
            ("n_gen", floats(&|x| x.n_gen)),
            ("sum_weights", floats(&|x| x.sum_weights)),
            ("weight", floats(&|x| Some(x.weight(set.luminosity_fb)))),
            ("luminosity_fb", floats(&|_| Some(set.luminosity_fb))),
            (
                "files",
                Arc::new(
                    s.iter()
                        .map(|x| {
                            let n = self.tables.iter().find(|(t, _)| *t == x.name);
                            Some(n.map_or(0, |(_, f)| f.len()) as u64)
                        })
                        .collect::<UInt64Array>(),
                ) as ArrayRef,
            ),
            ("colour", strings(|x| x.colour.clone())),
        ])
        .map_err(|e| self.input_error("samples", e))?;
        self.ctx
            .register_batch("samples", batch)
            .map(|_| ())
            .map_err(|e| self.input_error("samples", e))
    }
}

/// The Parquet files `patterns` name, in order, each once: a file as it is, a directory as its
/// `*.parquet` files sorted, a glob as its sorted matches. A pattern matching nothing is an error.
pub fn expand(table: &str, patterns: &[String]) -> Result<Vec<PathBuf>> {
    let fail = |message: String| YieldsError::Input {
        table: table.to_string(),
        message,
    };
    let mut files: Vec<PathBuf> = Vec::new();
    for pattern in patterns {
        let path = PathBuf::from(pattern);
        let matched: Vec<PathBuf> = if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(&path)
                .map_err(|e| fail(format!("cannot list {pattern}: {e}")))?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
                .collect();
            found.sort();
            found
        } else if path.is_file() {
            vec![path]
        } else {
            let mut found: Vec<PathBuf> = glob::glob(pattern)
                .map_err(|e| fail(format!("bad pattern '{pattern}': {e}")))?
                .filter_map(|p| p.ok())
                .filter(|p| p.is_file())
                .collect();
            found.sort();
            found
        };
        if matched.is_empty() {
            return Err(fail(format!("no Parquet file matches '{pattern}'")));
        }
        for f in matched {
            let f = f.canonicalize().unwrap_or(f);
            if !files.contains(&f) {
                files.push(f);
            }
        }
    }
    Ok(files)
}

fn describe(files: &[PathBuf]) -> String {
    match files {
        [one] => one.display().to_string(),
        many => format!("{} files ({} ...)", many.len(), many[0].display()),
    }
}
