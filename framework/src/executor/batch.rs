//! Processing one batch: paths in schedule order, producers run once for the union of the
//! events that still need them, then trigger results and the end-path modules.

use super::stats::{BatchStats, StepCount, Timing};
use crate::batch::EventBatch;
use crate::column::same_shape;
use crate::config::OnError;
use crate::error::{EventPlace, FrameworkError, ModuleError};
use crate::module::BatchOrigin;
use crate::schedule::{EndKind, NodeKind, Schedule};
use arrow::array::{Array, ArrayRef, BooleanArray, Int64Array, RecordBatch, UInt32Array};
use std::any::Any;
use std::time::Instant;

/// A processed batch on its way to the in-order stage.
pub(crate) struct Processed {
    /// Per end module: the rows an output writes.
    pub output_rows: Vec<Option<RecordBatch>>,
    /// Per end module: an analyzer's accumulator for this batch.
    pub accumulators: Vec<Option<Box<dyn Any + Send>>>,
    pub stats: BatchStats,
    /// The part of the source its events belong to.
    pub part: usize,
}

/// The state of one batch while its paths run.
pub(crate) struct BatchRun<'s> {
    s: &'s Schedule,
    batch: EventBatch,
    rows: usize,
    first_event: u64,
    origin: Option<BatchOrigin>,
    skipped: Vec<bool>,
    computed: Vec<Vec<bool>>,
    decisions: Vec<Vec<bool>>,
    alive: Vec<Vec<bool>>,
    stats: BatchStats,
}

enum Outcome {
    Products(Vec<ArrayRef>),
    Decisions(BooleanArray),
}

impl<'s> BatchRun<'s> {
    /// Starts a batch whose first event has stream index `first_event`, read from `origin`.
    pub fn new(
        s: &'s Schedule,
        batch: EventBatch,
        first_event: u64,
        origin: Option<BatchOrigin>,
        source: Timing,
    ) -> Self {
        let rows = batch.num_rows();
        let stats = BatchStats {
            events: rows as u64,
            timing: vec![Timing::default(); s.nodes.len() + s.end_modules.len()],
            source,
            steps: s
                .paths
                .iter()
                .map(|p| vec![StepCount::default(); p.steps.len()])
                .collect(),
            paths: vec![StepCount::default(); s.paths.len()],
            end_events: vec![0; s.end_modules.len()],
            ..Default::default()
        };
        BatchRun {
            s,
            batch,
            rows,
            first_event,
            origin,
            skipped: vec![false; rows],
            computed: vec![Vec::new(); s.nodes.len()],
            decisions: vec![Vec::new(); s.nodes.len()],
            alive: vec![vec![true; rows]; s.paths.len()],
            stats,
        }
    }

    /// Runs everything and hands back what the in-order stage needs.
    pub fn run(mut self) -> Result<Processed, FrameworkError> {
        self.run_paths()?;
        let masks: Vec<Vec<bool>> = (0..self.s.end_modules.len())
            .map(|i| self.end_mask(i))
            .collect();
        for (m, mask) in self.s.end_modules.iter().zip(&masks) {
            for &d in &m.deps {
                self.ensure(d, mask)?;
            }
        }
        // Products nobody needed in this batch still have a column, all null.
        for (node, n) in self.s.nodes.iter().enumerate() {
            if self.computed[node].is_empty() {
                for (name, dt) in &n.products {
                    self.insert(
                        name,
                        arrow::array::new_null_array(dt, self.rows),
                        Some(node),
                    )?;
                }
            }
        }
        for (p, path) in self.s.paths.iter().enumerate() {
            let passed: Vec<bool> = self.live(&self.alive[p]);
            let count = |v: &[bool]| v.iter().filter(|&&b| b).count() as u64;
            let errors = count(&self.skipped);
            self.stats.paths[p] = StepCount {
                visited: self.rows as u64,
                passed: count(&passed),
                errors,
            };
            self.insert(
                &format!("path.{}", path.name),
                std::sync::Arc::new(BooleanArray::from(passed)),
                None,
            )?;
        }
        let mut output_rows = Vec::new();
        let mut accumulators = Vec::new();
        for (i, m) in self.s.end_modules.iter().enumerate() {
            let mask = self.live(&masks[i]);
            let count = mask.iter().filter(|&&b| b).count();
            self.stats.end_events[i] = count as u64;
            let view = self.view(&m.columns, &mask, count, &m.label, &m.type_name)?;
            let start = Instant::now();
            let fail = |e: ModuleError| FrameworkError::Module {
                label: m.label.clone(),
                type_name: m.type_name.clone(),
                event: None,
                error: e,
            };
            match &m.kind {
                EndKind::Analyzer(a) => {
                    let mut acc = a.new_accumulator();
                    a.fill(acc.as_mut(), &view).map_err(fail)?;
                    accumulators.push(Some(acc));
                    output_rows.push(None);
                }
                EndKind::Output(_, schema) => {
                    let columns = m
                        .columns
                        .iter()
                        .map(|c| view.column(c).cloned())
                        .collect::<Result<Vec<_>, _>>()
                        .map_err(|e| fail(e.into()))?;
                    let rows = RecordBatch::try_new(schema.clone(), columns)
                        .map_err(|e| fail(e.into()))?;
                    output_rows.push(Some(rows));
                    accumulators.push(None);
                }
            }
            self.stats.timing[self.s.nodes.len() + i].record(start.elapsed(), count);
        }
        self.stats.skipped = self.skipped.iter().filter(|&&b| b).count() as u64;
        Ok(Processed {
            output_rows,
            accumulators,
            stats: self.stats,
            part: 0,
        })
    }

    fn run_paths(&mut self) -> Result<(), FrameworkError> {
        let s = self.s;
        for &node in &s.order {
            let occurrences: Vec<(usize, usize, bool)> = s
                .paths
                .iter()
                .enumerate()
                .filter_map(|(p, path)| {
                    path.steps
                        .iter()
                        .position(|st| st.node == node)
                        .map(|i| (p, i, path.steps[i].inverted))
                })
                .collect();
            let mut needed = vec![false; self.rows];
            for &(p, _, _) in &occurrences {
                for (n, &a) in needed.iter_mut().zip(&self.alive[p]) {
                    *n |= a;
                }
            }
            let visited: Vec<Vec<bool>> = occurrences
                .iter()
                .map(|&(p, _, _)| self.live(&self.alive[p]))
                .collect();
            self.ensure(node, &needed)?;
            let is_filter = matches!(s.nodes[node].kind, NodeKind::Filter(_));
            for (&(p, step, inverted), before) in occurrences.iter().zip(visited) {
                let mut count = StepCount::default();
                for r in 0..self.rows {
                    if !before[r] {
                        continue;
                    }
                    count.visited += 1;
                    let pass =
                        !self.skipped[r] && (!is_filter || self.decisions[node][r] != inverted);
                    if self.skipped[r] {
                        count.errors += 1;
                    } else if pass {
                        count.passed += 1;
                    }
                    self.alive[p][r] = pass;
                }
                self.stats.steps[p][step].add(count);
            }
        }
        Ok(())
    }

    /// The rows of `mask` that have not been skipped.
    fn live(&self, mask: &[bool]) -> Vec<bool> {
        mask.iter()
            .zip(&self.skipped)
            .map(|(&m, &s)| m && !s)
            .collect()
    }

    fn end_mask(&self, i: usize) -> Vec<bool> {
        let select = &self.s.end_modules[i].select;
        if select.is_empty() {
            return vec![true; self.rows];
        }
        (0..self.rows)
            .map(|r| select.iter().any(|&p| self.alive[p][r]))
            .collect()
    }

    /// Makes sure `node` has run for every live row of `needed`, running what it reads first.
    fn ensure(&mut self, node: usize, needed: &[bool]) -> Result<(), FrameworkError> {
        let s = self.s;
        let n = &s.nodes[node];
        loop {
            for &d in &n.deps {
                let pending = self.missing(node, needed);
                self.ensure(d, &pending)?;
            }
            let missing = self.missing(node, needed);
            let rows: Vec<usize> = (0..self.rows).filter(|&r| missing[r]).collect();
            if rows.is_empty() {
                return Ok(());
            }
            let view = self.view(&n.consumes, &missing, rows.len(), &n.label, &n.type_name)?;
            let start = Instant::now();
            let result = match &n.kind {
                NodeKind::Producer(p) => p.produce(&view).map(Outcome::Products),
                NodeKind::Filter(f) => f.filter(&view).map(Outcome::Decisions),
            };
            self.stats.timing[node].record(start.elapsed(), rows.len());
            match result {
                Ok(outcome) => return self.store(node, &missing, &rows, outcome),
                Err(e) => {
                    let row = e.row().and_then(|r| rows.get(r).copied());
                    match (row, s.process.on_error) {
                        (Some(r), OnError::SkipEvent) => self.skipped[r] = true,
                        _ => return Err(self.module_error(node, row, e)),
                    }
                }
            }
        }
    }

    fn missing(&self, node: usize, needed: &[bool]) -> Vec<bool> {
        let done = &self.computed[node];
        (0..self.rows)
            .map(|r| needed[r] && !self.skipped[r] && !done.get(r).copied().unwrap_or(false))
            .collect()
    }

    fn store(
        &mut self,
        node: usize,
        missing: &[bool],
        rows: &[usize],
        outcome: Outcome,
    ) -> Result<(), FrameworkError> {
        let n = &self.s.nodes[node];
        let first_run = self.computed[node].is_empty();
        match outcome {
            Outcome::Decisions(d) => {
                if d.len() != rows.len() {
                    return Err(self.module_error(
                        node,
                        None,
                        ModuleError::batch(format!(
                            "returned {} decisions for {} events",
                            d.len(),
                            rows.len()
                        )),
                    ));
                }
                if first_run {
                    self.decisions[node] = vec![false; self.rows];
                }
                for (i, &r) in rows.iter().enumerate() {
                    self.decisions[node][r] = d.is_valid(i) && d.value(i);
                }
            }
            Outcome::Products(arrays) => {
                if arrays.len() != n.products.len() {
                    return Err(self.module_error(
                        node,
                        None,
                        ModuleError::batch(format!(
                            "returned {} products, declared {}",
                            arrays.len(),
                            n.products.len()
                        )),
                    ));
                }
                for ((name, declared), array) in n.products.iter().zip(arrays) {
                    let array = self.conform(node, name, declared, array, rows.len())?;
                    let full = if rows.len() == self.rows {
                        array
                    } else {
                        let mut pos = 0u32;
                        let indices: UInt32Array = missing
                            .iter()
                            .map(|&m| {
                                m.then(|| {
                                    pos += 1;
                                    pos - 1
                                })
                            })
                            .collect();
                        arrow::compute::take(&array, &indices, None)
                            .map_err(|e| self.module_error(node, None, e.into()))?
                    };
                    let merged = if first_run {
                        full
                    } else {
                        let existing = self
                            .batch
                            .column(name)
                            .map_err(|e| self.module_error(node, None, e.into()))?
                            .clone();
                        arrow::compute::kernels::zip::zip(
                            &BooleanArray::from(missing.to_vec()),
                            &full,
                            &existing,
                        )
                        .map_err(|e| self.module_error(node, None, e.into()))?
                    };
                    self.insert(name, merged, Some(node))?;
                }
            }
        }
        if first_run {
            self.computed[node] = vec![false; self.rows];
        }
        for &r in rows {
            self.computed[node][r] = true;
        }
        Ok(())
    }

    /// Checks a product against its declaration, casting away differences of list item names.
    fn conform(
        &self,
        node: usize,
        name: &str,
        declared: &arrow::datatypes::DataType,
        array: ArrayRef,
        rows: usize,
    ) -> Result<ArrayRef, FrameworkError> {
        let bad = |m: String| self.module_error(node, None, ModuleError::batch(m));
        if array.len() != rows {
            return Err(bad(format!(
                "product '{name}' has {} rows for {rows} events",
                array.len()
            )));
        }
        if array.data_type() == declared {
            return Ok(array);
        }
        if !same_shape(array.data_type(), declared) {
            return Err(bad(format!(
                "product '{name}' is {}, declared {}",
                crate::column::type_name(array.data_type()),
                crate::column::type_name(declared)
            )));
        }
        arrow::compute::cast(&array, declared).map_err(|e| bad(e.to_string()))
    }

    fn insert(
        &mut self,
        name: &str,
        array: ArrayRef,
        node: Option<usize>,
    ) -> Result<(), FrameworkError> {
        self.batch.insert(name, array).map_err(|e| match node {
            Some(n) => self.module_error(n, None, e.into()),
            None => FrameworkError::Io(e.to_string()),
        })
    }

    /// The consumed columns of the rows in `mask` (no copy when every row is wanted).
    fn view(
        &self,
        columns: &[String],
        mask: &[bool],
        count: usize,
        label: &str,
        type_name: &str,
    ) -> Result<EventBatch, FrameworkError> {
        let fail = |e: ModuleError| FrameworkError::Module {
            label: label.to_string(),
            type_name: type_name.to_string(),
            event: None,
            error: e,
        };
        let selected = self
            .batch
            .select(columns.iter().map(String::as_str))
            .map_err(|e| fail(e.into()))?;
        if count == self.rows {
            return Ok(selected);
        }
        selected
            .filter(&BooleanArray::from(mask.to_vec()))
            .map_err(|e| fail(e.into()))
    }

    /// The event number of a row: the `event` column where the source has one.
    fn event_number(&self, row: usize) -> i64 {
        self.batch
            .column("event")
            .ok()
            .and_then(|c| c.as_any().downcast_ref::<Int64Array>())
            .filter(|a| a.is_valid(row))
            .map(|a| a.value(row))
            .unwrap_or((self.first_event + row as u64) as i64)
    }

    fn module_error(&self, node: usize, row: Option<usize>, source: ModuleError) -> FrameworkError {
        let n = &self.s.nodes[node];
        FrameworkError::Module {
            label: n.label.clone(),
            type_name: n.type_name.clone(),
            event: row.map(|r| EventPlace {
                number: self.event_number(r),
                input: self.origin.as_ref().map(|o| o.describe(r)),
            }),
            error: source,
        }
    }
}
