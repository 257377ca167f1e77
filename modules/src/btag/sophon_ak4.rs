//! `SophonAK4`: the published SophonAK4 tagger on the jets of a clustering module.
//!
//! Reads the particle columns and the jet products `<jets>.pt, .eta, .phi, .energy,
//! .n_constituents, .constituents` (constituent indices into the event's particles, the jets'
//! lists concatenated in jet order). Every selected jet of the whole batch goes through one
//! [`run_items`] call, at its real constituent count, batched by similar length.
//!
//! Products, one entry per jet: `prob_b` = Σ p[0..=4], `prob_c` = Σ p[5..=9], `prob_l` =
//! Σ p[10..=17] + Σ p[24..=27] + p[31] (MODELS.md), −1 for jets not evaluated (not selected or
//! without a valid constituent), as the paper's ntupler writes; optionally `probs`, the 32
//! probabilities (all −1 for jets not evaluated).

use super::features::{
    ConstituentOrder, EventParticles, JetAxis, jet_inputs, ordered_constituents,
};
use hh4b_framework::arrow::array::{ArrayRef, FixedSizeListArray, Float32Array, ListArray};
use hh4b_framework::arrow::buffer::{OffsetBuffer, ScalarBuffer};
use hh4b_framework::arrow::datatypes::{DataType, Field, Float32Type, Int32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, JaggedBuilder, ModuleError, Producer,
    ProductSpec, list_of,
};
use hh4b_onnx::{Batching, OnnxModel, SequenceItem, run_items};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// Number of SophonAK4 output classes.
pub const N_CLASSES: usize = 32;

/// The float particle columns the tagger reads, in the order it reads them.
pub const PARTICLE_F32: [&str; 8] = [
    "part_px",
    "part_py",
    "part_pz",
    "part_energy",
    "part_d0val",
    "part_d0err",
    "part_dzval",
    "part_dzerr",
];
const PARTICLE_I32: [&str; 2] = ["part_charge", "part_pid"];

fn default_model() -> PathBuf {
    PathBuf::from("../shared/models/sophonak4.onnx")
}
fn default_max_constituents() -> usize {
    128
}
fn default_items_per_call() -> usize {
    16
}

/// Parameters of [`SophonAK4`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SophonAK4Params {
    /// Label of the jet producer whose jets are tagged (e.g. `ak4`).
    pub jets: String,
    /// The SophonAK4 ONNX file (relative to the config file; the default, relative to the
    /// working directory, is the published model in ../shared of the repository root).
    #[serde(default = "default_model")]
    #[schemars(extend("x-path" = true))]
    pub model: PathBuf,
    /// At most this many constituents per jet, the first in `constituent_order` (the
    /// published helper: 128).
    #[serde(default = "default_max_constituents")]
    pub max_constituents: usize,
    /// "pt" (the default): a jet's constituents hardest first, as the published helper feeds
    /// clustered jets; "stored": as the jet lists them, as the paper's ntupler feeds Delphes'
    /// stored jets (`NtupleJets` with `constituents = "jet_candidates"`).
    #[serde(default)]
    pub constituent_order: ConstituentOrder,
    /// Tag only the leading `n` selected jets in pT; omitted: every selected jet.
    #[serde(default)]
    pub leading: Option<usize>,
    /// Jets are selected for tagging above this pT (GeV).
    #[serde(default)]
    pub pt_min: f64,
    /// Jets are selected for tagging below this |η|; omitted: no |η| requirement.
    #[serde(default)]
    pub abs_eta_max: Option<f64>,
    /// Also write `probs`, the 32 class probabilities per jet.
    #[serde(default)]
    pub write_probs: bool,
    /// Jets per model call (jets of similar constituent count are batched together).
    #[serde(default = "default_items_per_call")]
    pub items_per_call: usize,
    /// The former name of `items_per_call`, refused with a pointer to it (the job's events
    /// per batch are `[process] batch_size`).
    #[serde(default)]
    pub batch_size: Option<usize>,
}

/// Tags jets with SophonAK4; products `prob_b`, `prob_c`, `prob_l` and optionally `probs`.
#[derive(Debug)]
pub struct SophonAK4 {
    jets: String,
    model: Arc<OnnxModel>,
    max_constituents: usize,
    constituent_order: ConstituentOrder,
    leading: Option<usize>,
    pt_min: f64,
    abs_eta_max: f64,
    write_probs: bool,
    batching: Batching,
}

impl Configurable for SophonAK4 {
    const TYPE: &'static str = "SophonAK4";
    const SUMMARY: &'static str =
        "SophonAK4 b/c/light tagging of jets (products: prob_b, prob_c, prob_l, optional probs)";
    type Params = SophonAK4Params;

    fn build(p: SophonAK4Params, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.batch_size.is_some() {
            return Err(ModuleError::config(crate::RENAMED_BATCH_SIZE));
        }
        if p.max_constituents == 0 || p.items_per_call == 0 {
            return Err(ModuleError::config(
                "max_constituents and items_per_call must be at least 1",
            ));
        }
        if p.pt_min.is_nan() || p.abs_eta_max.is_some_and(|e| e.is_nan() || e <= 0.0) {
            return Err(ModuleError::config(
                "pt_min must be a number, abs_eta_max > 0",
            ));
        }
        let model = OnnxModel::shared(&p.model).map_err(ModuleError::config)?;
        model
            .expect_inputs(&[("pf_features", 17), ("pf_vectors", 4), ("pf_mask", 1)])
            .map_err(ModuleError::config)?;
        Ok(SophonAK4 {
            jets: p.jets,
            model,
            max_constituents: p.max_constituents,
            constituent_order: p.constituent_order,
            leading: p.leading,
            pt_min: p.pt_min,
            abs_eta_max: p.abs_eta_max.unwrap_or(f64::INFINITY),
            write_probs: p.write_probs,
            batching: Batching {
                max_batch: p.items_per_call,
            },
        })
    }
}

/// The flavour scores (B, C, L) from the 32 probabilities.
pub fn flavour_scores(p: &[f32]) -> [f32; 3] {
    let sum = |r: std::ops::RangeInclusive<usize>| p[r].iter().sum::<f32>();
    [sum(0..=4), sum(5..=9), sum(10..=17) + sum(24..=27) + p[31]]
}

impl SophonAK4 {
    fn jet_column(&self, name: &str) -> String {
        format!("{}.{name}", self.jets)
    }

    /// Which of an event's jets are tagged: selected by pT and |η|, the leading `n` of them.
    fn selected(&self, pt: &[f32], eta: &[f32]) -> Vec<bool> {
        let mut eligible: Vec<usize> = (0..pt.len())
            .filter(|&k| pt[k] as f64 > self.pt_min && (eta[k] as f64).abs() < self.abs_eta_max)
            .collect();
        eligible.sort_by(|&a, &b| pt[b].total_cmp(&pt[a]));
        if let Some(n) = self.leading {
            eligible.truncate(n);
        }
        let mut keep = vec![false; pt.len()];
        eligible.into_iter().for_each(|k| keep[k] = true);
        keep
    }

    /// The model inputs of every tagged jet of the batch, with each jet's global index.
    fn collect_inputs(
        &self,
        events: &EventBatch,
    ) -> Result<(Vec<SequenceItem>, Vec<usize>, Vec<i32>), ModuleError> {
        let f = |n: &str| events.jagged::<Float32Type>(n);
        let (px, py, pz, energy) = (
            f("part_px")?,
            f("part_py")?,
            f("part_pz")?,
            f("part_energy")?,
        );
        let (d0val, d0err, dzval, dzerr) = (
            f("part_d0val")?,
            f("part_d0err")?,
            f("part_dzval")?,
            f("part_dzerr")?,
        );
        let charge = events.jagged::<Int32Type>("part_charge")?;
        let pid = events.jagged::<Int32Type>("part_pid")?;
        let jf = |n: &str| events.jagged::<Float32Type>(&self.jet_column(n));
        let (jpt, jeta, jphi, je) = (jf("pt")?, jf("eta")?, jf("phi")?, jf("energy")?);
        let n_const = events.jagged::<Int32Type>(&self.jet_column("n_constituents"))?;
        let consts = events.jagged::<Int32Type>(&self.jet_column("constituents"))?;
        let mut items = Vec::new();
        let mut slots = Vec::new();
        let mut jets_per_event = Vec::with_capacity(events.num_rows());
        let mut global = 0usize;
        for row in 0..events.num_rows() {
            let parts = EventParticles {
                px: px.event(row),
                py: py.event(row),
                pz: pz.event(row),
                energy: energy.event(row),
                charge: charge.event(row),
                pid: pid.event(row),
                d0val: d0val.event(row),
                d0err: d0err.event(row),
                dzval: dzval.event(row),
                dzerr: dzerr.event(row),
            };
            parts.check().map_err(|c| {
                ModuleError::event(row, format!("'{c}' and 'part_px' differ in length"))
            })?;
            let (pt, eta, phi, e) = (
                jpt.event(row),
                jeta.event(row),
                jphi.event(row),
                je.event(row),
            );
            let (counts, list) = (n_const.event(row), consts.event(row));
            let n_jets = pt.len();
            if [eta.len(), phi.len(), e.len(), counts.len()]
                .iter()
                .any(|&l| l != n_jets)
            {
                return Err(ModuleError::event(
                    row,
                    format!("the '{}' jet columns differ in length", self.jets),
                ));
            }
            let total: i64 = counts.iter().map(|&c| c as i64).sum();
            if counts.iter().any(|&c| c < 0) || total != list.len() as i64 {
                return Err(ModuleError::event(
                    row,
                    format!(
                        "'{}' sums to {total} but '{}' holds {} indices",
                        self.jet_column("n_constituents"),
                        self.jet_column("constituents"),
                        list.len()
                    ),
                ));
            }
            let selected = self.selected(pt, eta);
            let mut offset = 0usize;
            for k in 0..n_jets {
                let slice = &list[offset..offset + counts[k] as usize];
                offset += counts[k] as usize;
                if !selected[k] {
                    continue;
                }
                let mut idx = Vec::with_capacity(slice.len());
                for &i in slice {
                    if i < 0 || i as usize >= parts.len() {
                        return Err(ModuleError::event(
                            row,
                            format!(
                                "jet {k} of '{}' has constituent {i}, the event has {} particles",
                                self.jets,
                                parts.len()
                            ),
                        ));
                    }
                    idx.push(i as usize);
                }
                let order = ordered_constituents(
                    &parts,
                    &idx,
                    self.max_constituents,
                    self.constituent_order,
                );
                let axis = JetAxis {
                    pt: pt[k],
                    eta: eta[k],
                    phi: phi[k],
                    energy: e[k],
                };
                if let Some(item) = jet_inputs(&parts, &axis, &order) {
                    items.push(item);
                    slots.push(global + k);
                }
            }
            global += n_jets;
            jets_per_event.push(n_jets as i32);
        }
        Ok((items, slots, jets_per_event))
    }
}

impl Producer for SophonAK4 {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let f32_list = list_of(DataType::Float32);
        let i32_list = list_of(DataType::Int32);
        let mut c: Vec<ColumnSpec> = PARTICLE_F32
            .iter()
            .map(|n| ColumnSpec::exact(*n, f32_list.clone()))
            .collect();
        c.extend(
            PARTICLE_I32
                .iter()
                .map(|n| ColumnSpec::exact(*n, i32_list.clone())),
        );
        for n in ["pt", "eta", "phi", "energy"] {
            c.push(ColumnSpec::exact(self.jet_column(n), f32_list.clone()));
        }
        for n in ["n_constituents", "constituents"] {
            c.push(ColumnSpec::exact(self.jet_column(n), i32_list.clone()));
        }
        c
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let mut p: Vec<ProductSpec> = ["prob_b", "prob_c", "prob_l"]
            .iter()
            .map(|n| ProductSpec::new(*n, list_of(DataType::Float32)))
            .collect();
        if self.write_probs {
            p.push(ProductSpec::new("probs", list_of(probs_type())));
        }
        p
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let (items, slots, jets_per_event) = self.collect_inputs(events)?;
        let outputs = run_items(&self.model, &items, self.batching).map_err(ModuleError::batch)?;
        let n_jets: usize = jets_per_event.iter().map(|&n| n as usize).sum();
        let mut probs = vec![-1.0f32; n_jets * N_CLASSES];
        let mut scores = vec![[-1.0f32; 3]; n_jets];
        for (slot, row) in slots.iter().zip(&outputs) {
            if row.len() != N_CLASSES {
                return Err(ModuleError::batch(format!(
                    "model '{}' gives {} outputs per jet, expected {N_CLASSES}",
                    self.model.path().display(),
                    row.len()
                )));
            }
            probs[slot * N_CLASSES..(slot + 1) * N_CLASSES].copy_from_slice(row);
            scores[*slot] = flavour_scores(row);
        }
        let mut arrays: Vec<ArrayRef> = (0..3)
            .map(|s| {
                let mut b =
                    JaggedBuilder::<Float32Type>::with_capacity(jets_per_event.len(), n_jets);
                let mut jet = 0;
                for &n in &jets_per_event {
                    for _ in 0..n {
                        b.push(scores[jet][s]);
                        jet += 1;
                    }
                    b.end_event();
                }
                b.finish()
            })
            .collect();
        if self.write_probs {
            arrays.push(probs_column(probs, &jets_per_event)?);
        }
        Ok(arrays)
    }
}

fn probs_type() -> DataType {
    DataType::FixedSizeList(
        Arc::new(Field::new("item", DataType::Float32, true)),
        N_CLASSES as i32,
    )
}

/// `List<FixedSizeList<Float32, 32>>`, one list of jets per event.
fn probs_column(probs: Vec<f32>, jets_per_event: &[i32]) -> Result<ArrayRef, ModuleError> {
    let item = Arc::new(Field::new("item", DataType::Float32, true));
    let values = Arc::new(Float32Array::from(probs));
    let fixed = FixedSizeListArray::try_new(item, N_CLASSES as i32, values, None)?;
    let mut offsets = Vec::with_capacity(jets_per_event.len() + 1);
    offsets.push(0i32);
    for &n in jets_per_event {
        offsets.push(offsets[offsets.len() - 1] + n);
    }
    let field = Arc::new(Field::new("item", probs_type(), true));
    let list = ListArray::try_new(
        field,
        OffsetBuffer::new(ScalarBuffer::from(offsets)),
        Arc::new(fixed),
        None,
    )?;
    Ok(Arc::new(list))
}
