//! `ParTClassifier`: the paper's event-level ParT ensemble (Supplementary Material, "ParT").
//!
//! The model inputs come from a weaver data config ([`hh4b_weaver`]): its `new_variables` are
//! evaluated on the batch, each input group is standardised, and each event is fed at its real
//! particle count truncated to the configured length (input order kept), batched with events of
//! similar multiplicity by [`run_items`] — or, with `real_length = false`, padded to the
//! configured length by the config's `pad_mode`, as weaver trains.
//!
//! Products per event: `scores` (the ensemble's mean of the models' probabilities,
//! `FixedSizeList<Float32, classes>`), `d` = Σ p[0..signal_classes) of those (= the mean of the
//! models' D), `d_qcd` = ΣS / (ΣS + p[signal_classes]), `n_particles` (particles fed; 0: not
//! evaluated), and per model `k`: `scores_k`, `d_k`. Events without particles get null scores
//! and discriminants (never NaN) and are counted ([`ParTClassifier::events_without_particles`]).

use super::event_features::{EVENT_PRODUCTS, PARTICLE_PRODUCTS};
use hh4b_framework::arrow::array::{ArrayRef, FixedSizeListArray, Float32Array, Int32Array};
use hh4b_framework::arrow::buffer::NullBuffer;
use hh4b_framework::arrow::datatypes::{DataType, Field};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, Producer, ProductSpec,
};
use hh4b_onnx::synthetic_items;
use hh4b_onnx::{Batching, OnnxModel, SequenceItem, run_items};
use hh4b_weaver::{
    BatchInputs, DataConfig, Evaluator, InputError, InputGroup, Length, common_length,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

fn default_classes() -> usize {
    138
}
fn default_signal_classes() -> usize {
    136
}
fn default_true() -> bool {
    true
}
fn default_items_per_call() -> usize {
    16
}

/// Parameters of [`ParTClassifier`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParTClassifierParams {
    /// The ONNX files of the ensemble (one or more), all fed by the one data config.
    #[schemars(extend("x-path" = true))]
    pub models: Vec<PathBuf>,
    /// The weaver data config (YAML) that defines the model inputs.
    #[schemars(extend("x-path" = true))]
    pub data_config: PathBuf,
    /// Label of an `EventFeatures` producer: the event sums and relative particle variables
    /// are read from its products instead of input columns of the same names.
    #[serde(default)]
    pub features: Option<String>,
    /// Outputs per model (the paper: 138).
    #[serde(default = "default_classes")]
    pub classes: usize,
    /// The first `signal_classes` outputs are summed into D; the next one is QCD (paper: 136).
    #[serde(default = "default_signal_classes")]
    pub signal_classes: usize,
    /// Feed each event at its own particle count (truncated to the configured length);
    /// `false`: pad every event to the configured length as weaver does in training.
    #[serde(default = "default_true")]
    pub real_length: bool,
    /// Events per model call (events of similar particle count are batched together).
    #[serde(default = "default_items_per_call")]
    pub items_per_call: usize,
    /// The former name of `items_per_call`, refused with a pointer to it (the job's events
    /// per batch are `[process] batch_size`).
    #[serde(default)]
    pub batch_size: Option<usize>,
}

/// Classifies events with an ensemble of ParT models; products `scores`, `d`, `d_qcd`,
/// `n_particles`, `scores_k`, `d_k`.
#[derive(Debug)]
pub struct ParTClassifier {
    config: DataConfig,
    config_path: PathBuf,
    /// The data-config input group of each model input, in the models' input order.
    groups: Vec<String>,
    columns: Vec<(String, String)>,
    models: Vec<Arc<OnnxModel>>,
    classes: usize,
    signal_classes: usize,
    length: Length,
    batching: Batching,
    empty: AtomicU64,
}

impl Configurable for ParTClassifier {
    const TYPE: &'static str = "ParTClassifier";
    const SUMMARY: &'static str = "ParT event classifier ensemble from a weaver data config (products: scores, d, d_qcd, per-model scores_k, d_k)";
    type Params = ParTClassifierParams;

    fn build(p: ParTClassifierParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.batch_size.is_some() {
            return Err(ModuleError::config(crate::RENAMED_BATCH_SIZE));
        }
        if p.models.is_empty() || p.items_per_call == 0 {
            return Err(ModuleError::config(
                "'models' must name at least one file and items_per_call be at least 1",
            ));
        }
        if p.signal_classes >= p.classes {
            return Err(ModuleError::config(format!(
                "signal_classes ({}) must be below classes ({}): the next class is QCD",
                p.signal_classes, p.classes
            )));
        }
        let config = DataConfig::from_path(&p.data_config).map_err(ModuleError::config)?;
        let models = p
            .models
            .iter()
            .map(|m| OnnxModel::shared(m).map_err(ModuleError::config))
            .collect::<Result<Vec<_>, _>>()?;
        let at_config = |message: String| {
            ModuleError::config(format!(
                "data config '{}': {message}",
                p.data_config.display()
            ))
        };
        let mut groups = Vec::new();
        let mut expected = Vec::new();
        for spec in models[0].inputs() {
            let g = config.input(&spec.name).ok_or_else(|| {
                at_config(format!(
                    "no input '{}' for the model '{}'",
                    spec.name,
                    models[0].path().display()
                ))
            })?;
            groups.push(g.name.clone());
            expected.push((g.name.as_str(), g.vars.len()));
        }
        for m in &models {
            m.expect_inputs(&expected)
                .map_err(|e| ModuleError::config(format!("{e} (from the data config)")))?;
        }
        let group_refs: Vec<&InputGroup> = groups.iter().filter_map(|g| config.input(g)).collect();
        common_length(&group_refs).map_err(|e| at_config(e.to_string()))?;
        let names = group_refs
            .iter()
            .flat_map(|g| g.vars.iter().map(|v| v.name.as_str()));
        let produced = |n: &str| EVENT_PRODUCTS.contains(&n) || PARTICLE_PRODUCTS.contains(&n);
        let columns = config
            .required_columns(names)
            .into_iter()
            .map(|n| match &p.features {
                Some(label) if produced(&n) => (format!("{label}.{n}"), n),
                _ => (n.clone(), n),
            })
            .collect();
        let classifier = ParTClassifier {
            groups,
            columns,
            models,
            classes: p.classes,
            signal_classes: p.signal_classes,
            length: if p.real_length {
                Length::Real
            } else {
                Length::Fixed
            },
            batching: Batching {
                max_batch: p.items_per_call,
            },
            empty: AtomicU64::new(0),
            config_path: p.data_config,
            config,
        };
        classifier.check_outputs()?;
        Ok(classifier)
    }
}

impl ParTClassifier {
    /// Events seen so far that had no particles (their scores are null).
    pub fn events_without_particles(&self) -> u64 {
        self.empty.load(Ordering::Relaxed)
    }

    /// Runs every model once on a synthetic one-particle event to check its outputs.
    fn check_outputs(&self) -> Result<(), ModuleError> {
        let item = synthetic_items(&self.models[0], 1, 1).remove(0);
        for m in &self.models {
            let rows = run_items(m, std::slice::from_ref(&item), self.batching)
                .map_err(ModuleError::config)?;
            self.check_row(m, rows.first().map_or(&[][..], Vec::as_slice))
                .map_err(ModuleError::config)?;
        }
        Ok(())
    }

    fn check_row(&self, model: &OnnxModel, row: &[f32]) -> Result<(), ModuleError> {
        let fail =
            |what: String| ModuleError::batch(format!("model '{}' {what}", model.path().display()));
        if row.len() != self.classes {
            return Err(fail(format!(
                "gives {} outputs per event, expected classes = {}",
                row.len(),
                self.classes
            )));
        }
        if row.iter().any(|v| !v.is_finite()) {
            return Err(fail("gave a non-finite score".into()));
        }
        Ok(())
    }

    /// The model inputs of every event with particles, and the rows they belong to.
    fn items(
        &self,
        events: &EventBatch,
    ) -> Result<(Vec<SequenceItem>, Vec<Option<usize>>), ModuleError> {
        let lookup = |name: &str| {
            let column = self
                .columns
                .iter()
                .find(|(_, var)| var == name)
                .map_or(name, |(c, _)| c.as_str());
            events.column(column).ok().cloned()
        };
        let mut evaluator = Evaluator::new(&self.config, events.num_rows(), lookup);
        let groups: Vec<&InputGroup> = self
            .groups
            .iter()
            .filter_map(|g| self.config.input(g))
            .collect();
        let context = |e: InputError| {
            ModuleError::batch(format!("data config '{}': {e}", self.config_path.display()))
        };
        let inputs = BatchInputs::evaluate(&mut evaluator, groups).map_err(context)?;
        let mut items = Vec::new();
        let mut slots = Vec::with_capacity(events.num_rows());
        for row in 0..events.num_rows() {
            let event = inputs.event(row, self.length).map_err(|e| {
                ModuleError::event(
                    row,
                    format!("data config '{}': {e}", self.config_path.display()),
                )
            })?;
            match event {
                Some((len, buffers)) => {
                    slots.push(Some(items.len()));
                    items.push(SequenceItem {
                        len,
                        inputs: buffers,
                    });
                }
                None => slots.push(None),
            }
        }
        Ok((items, slots))
    }
}

impl Producer for ParTClassifier {
    fn consumes(&self) -> Vec<ColumnSpec> {
        self.columns
            .iter()
            .map(|(c, _)| ColumnSpec::any(c.clone()))
            .collect()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let mut p = vec![
            ProductSpec::new("scores", scores_type(self.classes)),
            ProductSpec::new("d", DataType::Float32),
            ProductSpec::new("d_qcd", DataType::Float32),
            ProductSpec::new("n_particles", DataType::Int32),
        ];
        for k in 0..self.models.len() {
            p.push(ProductSpec::new(
                format!("scores_{k}"),
                scores_type(self.classes),
            ));
            p.push(ProductSpec::new(format!("d_{k}"), DataType::Float32));
        }
        p
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let (items, slots) = self.items(events)?;
        let empty = slots.iter().filter(|s| s.is_none()).count();
        self.empty.fetch_add(empty as u64, Ordering::Relaxed);
        let mut per_model = Vec::with_capacity(self.models.len());
        for m in &self.models {
            let rows = run_items(m, &items, self.batching).map_err(ModuleError::batch)?;
            for row in &rows {
                self.check_row(m, row)?;
            }
            per_model.push(rows);
        }
        let n = items.len();
        let mean: Vec<Vec<f32>> = (0..n)
            .map(|i| {
                (0..self.classes)
                    .map(|c| {
                        per_model.iter().map(|rows| rows[i][c]).sum::<f32>()
                            / per_model.len() as f32
                    })
                    .collect()
            })
            .collect();
        let s = self.signal_classes;
        let d = |p: &[f32]| p[..s].iter().sum::<f32>();
        let d_qcd = |p: &[f32]| {
            let (signal, qcd) = (d(p), p[s]);
            (signal + qcd > 0.0).then(|| signal / (signal + qcd))
        };
        let fed: Vec<i32> = slots
            .iter()
            .map(|s| s.map_or(0, |i| items[i].len as i32))
            .collect();
        let mut out: Vec<ArrayRef> = vec![
            self.scores_column(&mean, &slots)?,
            per_event(&slots, |i| Some(d(&mean[i]))),
            per_event(&slots, |i| d_qcd(&mean[i])),
            Arc::new(Int32Array::from(fed)),
        ];
        for rows in &per_model {
            out.push(self.scores_column(rows, &slots)?);
            out.push(per_event(&slots, |i| Some(d(&rows[i]))));
        }
        Ok(out)
    }
}

impl ParTClassifier {
    /// `FixedSizeList<Float32, classes>`, null for events without scores.
    fn scores_column(
        &self,
        rows: &[Vec<f32>],
        slots: &[Option<usize>],
    ) -> Result<ArrayRef, ModuleError> {
        let mut values = Vec::with_capacity(slots.len() * self.classes);
        for slot in slots {
            match slot {
                Some(i) => values.extend_from_slice(&rows[*i]),
                None => values.extend(std::iter::repeat_n(0.0, self.classes)),
            }
        }
        let valid = NullBuffer::from(slots.iter().map(Option::is_some).collect::<Vec<bool>>());
        let item = Arc::new(Field::new("item", DataType::Float32, true));
        let list = FixedSizeListArray::try_new(
            item,
            self.classes as i32,
            Arc::new(Float32Array::from(values)),
            Some(valid),
        )?;
        Ok(Arc::new(list))
    }
}

fn scores_type(classes: usize) -> DataType {
    DataType::FixedSizeList(
        Arc::new(Field::new("item", DataType::Float32, true)),
        classes as i32,
    )
}

/// A Float32 column with `value(item)` for events with an item, null for the others.
fn per_event(slots: &[Option<usize>], value: impl Fn(usize) -> Option<f32>) -> ArrayRef {
    Arc::new(
        slots
            .iter()
            .map(|s| s.and_then(&value))
            .collect::<Float32Array>(),
    )
}

#[cfg(test)]
#[path = "classifier_tests.rs"]
mod tests;
