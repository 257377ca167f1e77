//! One batch of Delphes branches into the paper's ntuple columns, as the paper's ntupler
//! computes them (`shared/reference/NTUPLER.md`, sections 2–4 and 8):
//!
//! - particles: `ParticleFlowCandidate` in branch order with |η| ≤ 5 and pT > 0 (PUPPI's
//!   zeroed candidates dropped); the 4-vector from (PT, Eta, Phi, Mass), so `part_energy` is
//!   √((pT cosh η)² + m²) and not the member `E`; `part_dzval` = DZ − Vertex[0].Z for DZ ≠ 0;
//!   impact parameters in mm as Delphes gives them; Δη, Δφ, ΔR to the candidates' sum;
//! - `pfcand_sum_*`: that sum's mass, pT, η, φ, energy, and ΣpT (`pfcand_sum_HT`);
//! - `gen_higgs1/2_*`: the first two `Particle`s in index order with |PID| 25 or 35 and
//!   status 22 (zeros unless both exist), `gen_dihiggs_mass` and `gen_dihiggs_HT`;
//! - `gen_bhadron_*`: b hadrons (hundreds or thousands digit 5) with no b-hadron daughter,
//!   and `gen_bhadron_fromhh`: whether a chain of mothers reaches a Higgs boson through a b
//!   quark directly below it;
//! - `genpart_*` (pt, eta, phi, energy, pid): the tops, Ws, Zs and Higgs bosons with their
//!   decay products, and `process_index` counted from them (`gen_parts`), unless the sample
//!   sets its own;
//! - `event` (Event.Number), `weight` (the first Weight.Weight), `gen_weight` (all of them),
//!   and the sample's `process`;
//! - `part_label`, `part_fjlabel` where the source names their jet collections: the index of
//!   the stored jet that holds each candidate (`jet_labels`).
//!
//! Computed in f64 from the float members, stored as f32, as the ntupler's TLorentzVectors do.

use super::candidate_boson::{PARTICLE_IDS, PARTICLE_REFS, ParticleBosons};
use super::gen_parts::{process_index, stored_particles};
use super::jet_labels::{CANDIDATE_IDS, Constituents, JetLabel};
use super::stored_jets::{self, Candidate, StoredJets};
use crate::btag::features::wrap_phi;
use hh4b_framework::ModuleError;
use hh4b_framework::arrow::array::{
    ArrayRef, Float32Array, Int32Array, Int64Array, RecordBatch, StringArray,
};
use hh4b_framework::arrow::datatypes::{
    DataType, Field, Float32Type, Int32Type, Int64Type, Schema, SchemaRef, UInt32Type,
};
use hh4b_framework::batch::EventBatch;
use hh4b_framework::column::list_of;
use hh4b_framework::jagged::{Jagged, JaggedBuilder, Nested};
use std::collections::HashMap;
use std::sync::Arc;

/// The Delphes branches every conversion reads (with their names inside it).
const BRANCHES: [&str; 28] = [
    "Event.Number",
    "Weight.Weight",
    "ParticleFlowCandidate.PT",
    "ParticleFlowCandidate.Eta",
    "ParticleFlowCandidate.Phi",
    "ParticleFlowCandidate.Mass",
    "ParticleFlowCandidate.Charge",
    "ParticleFlowCandidate.PID",
    "ParticleFlowCandidate.D0",
    "ParticleFlowCandidate.DZ",
    "ParticleFlowCandidate.ErrorD0",
    "ParticleFlowCandidate.ErrorDZ",
    "Vertex.Z",
    "Particle.PID",
    "Particle.Status",
    "Particle.M1",
    "Particle.M2",
    "Particle.D1",
    "Particle.D2",
    "Particle.Charge",
    "Particle.Px",
    "Particle.Py",
    "Particle.Pz",
    "Particle.E",
    "Particle.PT",
    "Particle.Eta",
    "Particle.Phi",
    "Particle.Mass",
];

/// Scalar Float32 columns, in order after `event`, `process`, `process_index`, `weight`.
const EVENT_F32: [&str; 16] = [
    "pfcand_sum_mass",
    "pfcand_sum_HT",
    "pfcand_sum_pt",
    "pfcand_sum_eta",
    "pfcand_sum_phi",
    "pfcand_sum_energy",
    "gen_higgs1_pt",
    "gen_higgs1_eta",
    "gen_higgs1_phi",
    "gen_higgs1_mass",
    "gen_higgs2_pt",
    "gen_higgs2_eta",
    "gen_higgs2_phi",
    "gen_higgs2_mass",
    "gen_dihiggs_mass",
    "gen_dihiggs_HT",
];

/// Per-particle columns.
const PART_F32: [&str; 15] = [
    "part_px",
    "part_py",
    "part_pz",
    "part_energy",
    "part_mass",
    "part_pt",
    "part_eta",
    "part_phi",
    "part_d0val",
    "part_d0err",
    "part_dzval",
    "part_dzerr",
    "part_deta",
    "part_dphi",
    "part_dr",
];
const PART_I32: [&str; 2] = ["part_charge", "part_pid"];

/// Per-b-hadron columns.
const BHADRON_F32: [&str; 8] = [
    "gen_bhadron_px",
    "gen_bhadron_py",
    "gen_bhadron_pz",
    "gen_bhadron_energy",
    "gen_bhadron_mass",
    "gen_bhadron_pt",
    "gen_bhadron_eta",
    "gen_bhadron_phi",
];
const BHADRON_I32: [&str; 3] = [
    "gen_bhadron_fromhh",
    "gen_bhadron_charge",
    "gen_bhadron_pid",
];

/// Per-stored-particle columns (`gen_parts`), then `genpart_pid`.
const GENPART_F32: [&str; 4] = ["genpart_pt", "genpart_eta", "genpart_phi", "genpart_energy"];

/// Candidates the ntupler keeps: |η| ≤ 5 (NTUPLER.md §2).
const ABS_ETA_MAX: f32 = 5.0;
/// |PID| of the Higgs bosons (SM and a second one) and the status of the hard process's.
pub(super) const HIGGS_PIDS: [i32; 2] = [25, 35];
pub(super) const HARD_STATUS: i32 = 22;
/// The ntupler's cap on the mother search of one b hadron (NTUPLER.md §8).
const MAX_POPS: usize = 1000;

/// How one source's batches are converted: the sample, and the jet collections that label
/// the candidates.
pub(crate) struct Conversion {
    process: Arc<str>,
    /// Replaces the `process_index` counted from each event's record.
    sample_index: Option<i32>,
    labels: Vec<JetLabel>,
    schema: SchemaRef,
}

impl Conversion {
    /// `jets` and `fat_jets` name the collections of `part_label` and `part_fjlabel` (no
    /// column where `None`).
    pub(crate) fn new(
        process: &str,
        sample_index: Option<i32>,
        jets: Option<String>,
        fat_jets: Option<String>,
    ) -> Self {
        let labels: Vec<JetLabel> = [
            ("part_label", "jet", jets),
            ("part_fjlabel", "fj", fat_jets),
        ]
        .into_iter()
        .filter_map(|(column, prefix, c)| {
            c.map(|collection| JetLabel {
                column,
                prefix,
                collection,
            })
        })
        .collect();
        let schema = schema(&labels);
        Conversion {
            process: process.into(),
            sample_index,
            labels,
            schema,
        }
    }

    /// The Delphes branches read.
    pub(crate) fn branches(&self) -> Vec<String> {
        let mut branches: Vec<String> = BRANCHES.iter().map(|b| b.to_string()).collect();
        branches.extend([PARTICLE_REFS.to_string(), PARTICLE_IDS.to_string()]);
        if !self.labels.is_empty() {
            branches.push(CANDIDATE_IDS.into());
            branches.extend(self.labels.iter().map(JetLabel::branch));
            branches.extend(self.labels.iter().flat_map(stored_jets::branches));
        }
        branches
    }

    /// The columns every converted batch has.
    pub(crate) fn schema(&self) -> SchemaRef {
        self.schema.clone()
    }
}

fn schema(labels: &[JetLabel]) -> SchemaRef {
    let scalar = |n: &str, t: DataType| Field::new(n, t, false);
    let list = |n: &str, t: DataType| Field::new(n, list_of(t), false);
    let mut fields = vec![
        scalar("event", DataType::Int64),
        scalar("process", DataType::Utf8),
        scalar("process_index", DataType::Int32),
        scalar("weight", DataType::Float32),
    ];
    fields.extend(EVENT_F32.iter().map(|n| scalar(n, DataType::Float32)));
    fields.extend(PART_F32.iter().map(|n| list(n, DataType::Float32)));
    fields.extend(PART_I32.iter().map(|n| list(n, DataType::Int32)));
    fields.push(list("gen_part_boson", DataType::Int32));
    fields.extend(labels.iter().map(|l| list(l.column, DataType::Int32)));
    fields.extend(BHADRON_F32.iter().map(|n| list(n, DataType::Float32)));
    fields.extend(BHADRON_I32.iter().map(|n| list(n, DataType::Int32)));
    fields.extend(GENPART_F32.iter().map(|n| list(n, DataType::Float32)));
    fields.push(list("genpart_pid", DataType::Int32));
    fields.push(list("gen_weight", DataType::Float32));
    fields.extend(labels.iter().flat_map(stored_jets::fields));
    Arc::new(Schema::new(fields))
}

/// The Delphes collections of one batch, viewed without copying.
struct Inputs<'a> {
    number: Jagged<'a, i64>,
    weight: Jagged<'a, f32>,
    pf_f32: [Jagged<'a, f32>; 8],
    pf_i32: [Jagged<'a, i32>; 2],
    vertex_z: Jagged<'a, f32>,
    gen_i32: [Jagged<'a, i32>; 7],
    gen_f32: [Jagged<'a, f32>; 8],
}

impl<'a> Inputs<'a> {
    fn new(b: &'a EventBatch) -> Result<Self, ModuleError> {
        let f = |n: &str| b.jagged::<Float32Type>(n);
        let i = |n: &str| b.jagged::<Int32Type>(n);
        let pf = |m: &str| format!("ParticleFlowCandidate.{m}");
        let record = |m: &str| format!("Particle.{m}");
        let pf_f32 = ["PT", "Eta", "Phi", "Mass", "D0", "DZ", "ErrorD0", "ErrorDZ"];
        let gen_i32 = ["PID", "Status", "M1", "M2", "D1", "D2", "Charge"];
        let gen_f32 = ["Px", "Py", "Pz", "E", "PT", "Eta", "Phi", "Mass"];
        Ok(Inputs {
            number: b.jagged::<Int64Type>("Event.Number")?,
            weight: f("Weight.Weight")?,
            pf_f32: try_map(pf_f32, |m| f(&pf(m)))?,
            pf_i32: try_map(["Charge", "PID"], |m| i(&pf(m)))?,
            vertex_z: f("Vertex.Z")?,
            gen_i32: try_map(gen_i32, |m| i(&record(m)))?,
            gen_f32: try_map(gen_f32, |m| f(&record(m)))?,
        })
    }

    /// The candidates the ntupler keeps in event `row` (NTUPLER.md §2), by index.
    fn selected(&self, row: usize) -> Vec<usize> {
        let (pt, eta) = (self.pf_f32[0].event(row), self.pf_f32[1].event(row));
        (0..pt.len())
            .filter(|&i| eta[i].abs() <= ABS_ETA_MAX && pt[i] > 0.0)
            .collect()
    }

    /// Each of event `row`'s candidates by its unique id (`ids`, the event's `fUniqueID`s,
    /// checked as long as the members): its 4-vector (from PT, Eta, Phi, Mass) and its index
    /// among the `keep` ones, the part_* columns.
    fn candidates_by_id(
        &self,
        ids: &[u32],
        keep: &[usize],
        row: usize,
    ) -> Result<HashMap<u32, Candidate>, ModuleError> {
        let [pt, eta, phi, mass] = [0, 1, 2, 3].map(|k| self.pf_f32[k].event(row));
        if ids.len() != pt.len() {
            return Err(ModuleError::event(
                row,
                format!(
                    "{CANDIDATE_IDS} differs in length from the candidates' members (a corrupt file?)"
                ),
            ));
        }
        let mut part = vec![None; ids.len()];
        for (k, &i) in keep.iter().enumerate() {
            part[i] = Some(k as i32);
        }
        Ok(ids
            .iter()
            .enumerate()
            .map(|(i, &id)| {
                let v = |c: &[f32]| f64::from(c[i]);
                let p4 = P4::from_pt_eta_phi_m(v(pt), v(eta), v(phi), v(mass));
                (id, Candidate { p4, part: part[i] })
            })
            .collect())
    }

    /// Checks that every member of a collection has the same length in event `row`.
    fn check_lengths(&self, row: usize) -> Result<(), ModuleError> {
        let pf = self.pf_f32.iter().map(|c| c.count(row));
        let pf: Vec<usize> = pf.chain(self.pf_i32.iter().map(|c| c.count(row))).collect();
        let particles = self.gen_f32.iter().map(|c| c.count(row));
        let particles: Vec<usize> = particles
            .chain(self.gen_i32.iter().map(|c| c.count(row)))
            .collect();
        for (counts, collection) in [(pf, "ParticleFlowCandidate"), (particles, "Particle")] {
            if counts.windows(2).any(|w| w[0] != w[1]) {
                return Err(ModuleError::event(
                    row,
                    format!("the {collection} members differ in length (a corrupt file?)"),
                ));
            }
        }
        Ok(())
    }
}

fn try_map<const N: usize, T>(
    names: [&str; N],
    f: impl Fn(&str) -> Result<T, hh4b_framework::error::ColumnError>,
) -> Result<[T; N], ModuleError> {
    let mut out = Vec::with_capacity(N);
    for n in names {
        out.push(f(n)?);
    }
    out.try_into()
        .map_err(|_| ModuleError::batch("internal: column count"))
}

/// A 4-vector (px, py, pz, E) in f64.
#[derive(Clone, Copy, Default)]
pub(super) struct P4 {
    pub(super) px: f64,
    pub(super) py: f64,
    pub(super) pz: f64,
    pub(super) e: f64,
}

impl P4 {
    /// As `TLorentzVector::SetPtEtaPhiM`: the pT's magnitude, and `SetXYZM`'s energy,
    /// √(p² + m²), or √max(p² − m², 0) for a negative mass.
    pub(super) fn from_pt_eta_phi_m(pt: f64, eta: f64, phi: f64, m: f64) -> P4 {
        let pt = pt.abs();
        let (px, py, pz) = (pt * phi.cos(), pt * phi.sin(), pt * eta.sinh());
        let p2 = px * px + py * py + pz * pz;
        let e = match m >= 0.0 {
            true => (p2 + m * m).sqrt(),
            false => (p2 - m * m).max(0.0).sqrt(),
        };
        P4 { px, py, pz, e }
    }

    /// No momentum and no direction: a candidate of zero pT at Delphes' |η| = 999.9, whose
    /// pz is 0 · sinh(η), not a number.
    pub(super) fn is_null(self) -> bool {
        self.px == 0.0 && self.py == 0.0 && !self.pz.is_finite()
    }

    fn add(self, o: P4) -> P4 {
        P4 {
            px: self.px + o.px,
            py: self.py + o.py,
            pz: self.pz + o.pz,
            e: self.e + o.e,
        }
    }

    fn pt(self) -> f64 {
        self.px.hypot(self.py)
    }

    /// As ROOT's `TLorentzVector::M`: −√(−m²) for a spacelike vector.
    fn mass(self) -> f64 {
        let m2 = self.e * self.e - self.px * self.px - self.py * self.py - self.pz * self.pz;
        match m2 < 0.0 {
            true => -(-m2).sqrt(),
            false => m2.sqrt(),
        }
    }

    /// As ROOT's `TVector3::Eta` (±1e10 along the beam).
    fn eta(self) -> f64 {
        let pt = self.pt();
        match pt == 0.0 {
            true if self.pz == 0.0 => 0.0,
            true => 1e10_f64.copysign(self.pz),
            false => (self.pz / pt).asinh(),
        }
    }

    fn phi(self) -> f64 {
        match self.px == 0.0 && self.py == 0.0 {
            true => 0.0,
            false => self.py.atan2(self.px),
        }
    }
}

/// The output columns being filled.
struct Columns {
    event_f32: Vec<Vec<f32>>,
    part_f32: Vec<JaggedBuilder<Float32Type>>,
    part_i32: Vec<JaggedBuilder<Int32Type>>,
    bhadron_f32: Vec<JaggedBuilder<Float32Type>>,
    bhadron_i32: Vec<JaggedBuilder<Int32Type>>,
    genpart_f32: Vec<JaggedBuilder<Float32Type>>,
    genpart_pid: JaggedBuilder<Int32Type>,
}

impl Columns {
    fn new(rows: usize) -> Self {
        Columns {
            event_f32: vec![Vec::with_capacity(rows); EVENT_F32.len()],
            part_f32: builders(PART_F32.len(), rows),
            part_i32: builders(PART_I32.len(), rows),
            bhadron_f32: builders(BHADRON_F32.len(), rows),
            bhadron_i32: builders(BHADRON_I32.len(), rows),
            genpart_f32: builders(GENPART_F32.len(), rows),
            genpart_pid: JaggedBuilder::with_capacity(rows, 0),
        }
    }
}

fn builders<P: hh4b_framework::arrow::datatypes::ArrowPrimitiveType>(
    n: usize,
    rows: usize,
) -> Vec<JaggedBuilder<P>> {
    (0..n)
        .map(|_| JaggedBuilder::with_capacity(rows, 0))
        .collect()
}

impl Conversion {
    /// Converts one batch of the Delphes branches ([`Conversion::branches`]).
    pub(crate) fn convert(&self, batch: RecordBatch) -> Result<RecordBatch, ModuleError> {
        let rows = batch.num_rows();
        let batch = EventBatch::from_record_batch(&batch);
        let inputs = Inputs::new(&batch)?;
        let jets = self
            .labels
            .iter()
            .map(|l| Constituents::of(&batch, l))
            .collect::<Result<Vec<_>, _>>()?;
        let ids = match jets.is_empty() {
            true => None,
            false => Some(batch.jagged::<UInt32Type>(CANDIDATE_IDS)?),
        };
        let mut stored = self
            .labels
            .iter()
            .map(|l| StoredJets::of(&batch, l, rows))
            .collect::<Result<Vec<_>, _>>()?;
        let refs = batch.nested::<UInt32Type>(PARTICLE_REFS)?;
        let particle_ids = batch.jagged::<UInt32Type>(PARTICLE_IDS)?;
        let mut boson = JaggedBuilder::<Int32Type>::with_capacity(rows, 0);
        let mut out = Columns::new(rows);
        let mut labels = builders::<Int32Type>(jets.len(), rows);
        let mut events = Vec::with_capacity(rows);
        let mut weights = Vec::with_capacity(rows);
        let mut indices = Vec::with_capacity(rows);
        let mut gen_weight = JaggedBuilder::<Float32Type>::with_capacity(rows, rows);
        for row in 0..rows {
            inputs.check_lengths(row)?;
            let number = inputs.number.event(row);
            events.push(number.first().copied().unwrap_or(row as i64));
            let w = inputs.weight.event(row);
            weights.push(w.first().copied().unwrap_or(1.0));
            gen_weight.push_event(w);
            let keep = inputs.selected(row);
            let sums = particles(&inputs, row, &keep, &mut out);
            let record = GenRecord::of(&inputs, row);
            if let Some(ids) = &ids {
                label_candidates(ids, &jets, row, &keep, &mut labels)?;
                let candidates = inputs.candidates_by_id(ids.event(row), &keep, row)?;
                for (s, constituents) in stored.iter_mut().zip(&jets) {
                    s.push_event(row, constituents, &candidates, &record)?;
                }
            }
            let pair = higgs_indices(&record);
            let bosons = ParticleBosons::trace(&record, pair);
            candidate_bosons(&bosons, &refs, &particle_ids, row, &keep, &mut boson)?;
            let higgs = higgs_pair(&record, pair);
            for (col, v) in out.event_f32.iter_mut().zip(sums.into_iter().chain(higgs)) {
                col.push(v as f32);
            }
            b_hadrons(&record, &mut out);
            let stored = stored_particles(&record);
            gen_parts(&record, &stored, &mut out);
            indices.push(
                self.sample_index
                    .unwrap_or_else(|| process_index(&record, &stored)),
            );
        }
        let mut arrays: Vec<ArrayRef> = vec![
            Arc::new(Int64Array::from(events)),
            Arc::new(StringArray::from(vec![&*self.process; rows])),
            Arc::new(Int32Array::from(indices)),
            Arc::new(Float32Array::from(weights)),
        ];
        arrays.extend(
            out.event_f32
                .into_iter()
                .map(|v| Arc::new(Float32Array::from(v)) as ArrayRef),
        );
        arrays.extend(out.part_f32.into_iter().map(JaggedBuilder::finish));
        arrays.extend(out.part_i32.into_iter().map(JaggedBuilder::finish));
        arrays.push(boson.finish());
        arrays.extend(labels.into_iter().map(JaggedBuilder::finish));
        arrays.extend(out.bhadron_f32.into_iter().map(JaggedBuilder::finish));
        arrays.extend(out.bhadron_i32.into_iter().map(JaggedBuilder::finish));
        arrays.extend(out.genpart_f32.into_iter().map(JaggedBuilder::finish));
        arrays.push(out.genpart_pid.finish());
        arrays.push(gen_weight.finish());
        arrays.extend(stored.into_iter().flat_map(StoredJets::finish));
        Ok(RecordBatch::try_new(self.schema(), arrays)?)
    }
}

/// `gen_part_boson` of each selected candidate (`keep`) of event `row` (`candidate_boson`).
fn candidate_bosons(
    bosons: &ParticleBosons,
    refs: &Nested<u32>,
    particle_ids: &Jagged<u32>,
    row: usize,
    keep: &[usize],
    out: &mut JaggedBuilder<Int32Type>,
) -> Result<(), ModuleError> {
    let ids = particle_ids.event(row);
    if ids.len() != bosons.len() {
        return Err(ModuleError::event(
            row,
            format!("{PARTICLE_IDS} differs in length from the Particle members (a corrupt file?)"),
        ));
    }
    let index: HashMap<u32, usize> = ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let refs: Vec<&[u32]> = refs.objects(row).collect();
    if keep.last().is_some_and(|&i| i >= refs.len()) {
        return Err(ModuleError::event(
            row,
            format!("{PARTICLE_REFS} has fewer arrays than the candidates (a corrupt file?)"),
        ));
    }
    for &i in keep {
        out.push(bosons.candidate(refs[i], &index));
    }
    out.end_event();
    Ok(())
}

/// The label of each selected candidate (`keep`) of event `row`, one column per collection.
fn label_candidates(
    ids: &Jagged<u32>,
    jets: &[Constituents],
    row: usize,
    keep: &[usize],
    labels: &mut [JaggedBuilder<Int32Type>],
) -> Result<(), ModuleError> {
    let ids = ids.event(row);
    if keep.last().is_some_and(|&i| i >= ids.len()) {
        return Err(ModuleError::event(
            row,
            format!("{CANDIDATE_IDS} has fewer values than the candidates (a corrupt file?)"),
        ));
    }
    for (constituents, column) in jets.iter().zip(labels) {
        let owners = constituents.owners(row);
        for &i in keep {
            column.push(owners.get(&ids[i]).copied().unwrap_or(-1));
        }
        column.end_event();
    }
    Ok(())
}

/// The event's selected candidates (`keep`) into the particle columns; returns the `pfcand_sum_*`
/// values in [`EVENT_F32`] order.
fn particles(inputs: &Inputs, row: usize, keep: &[usize], out: &mut Columns) -> [f64; 6] {
    let [pt, eta, phi, mass, d0, dz, d0err, dzerr] = inputs.pf_f32.map(|c| c.event(row));
    let [charge, pid] = inputs.pf_i32.map(|c| c.event(row));
    let pv_z = inputs.vertex_z.event(row).first().copied();
    let p4: Vec<P4> = keep
        .iter()
        .map(|&i| P4::from_pt_eta_phi_m(pt[i].into(), eta[i].into(), phi[i].into(), mass[i].into()))
        .collect();
    let sum = p4.iter().fold(P4::default(), |s, &p| s.add(p));
    let (sum_eta, sum_phi) = (sum.eta(), sum.phi());
    let ht: f64 = keep.iter().map(|&i| f64::from(pt[i])).sum();
    for (&i, p) in keep.iter().zip(&p4) {
        let dzval = match (pv_z, dz[i] != 0.0) {
            (Some(z), true) => f64::from(dz[i]) - f64::from(z),
            _ => f64::from(dz[i]),
        };
        let deta = p.eta() - sum_eta;
        let dphi = wrap_phi(p.phi() - sum_phi);
        let values = [
            p.px,
            p.py,
            p.pz,
            p.e,
            mass[i].into(),
            pt[i].into(),
            eta[i].into(),
            phi[i].into(),
            d0[i].into(),
            d0err[i].into(),
            dzval,
            dzerr[i].into(),
            deta,
            dphi,
            deta.hypot(dphi),
        ];
        for (col, v) in out.part_f32.iter_mut().zip(values) {
            col.push(v as f32);
        }
        out.part_i32[0].push(charge[i]);
        out.part_i32[1].push(pid[i]);
    }
    out.part_f32.iter_mut().for_each(JaggedBuilder::end_event);
    out.part_i32.iter_mut().for_each(JaggedBuilder::end_event);
    [sum.mass(), ht, sum.pt(), sum_eta, sum_phi, sum.e]
}

/// The generator record of one event, by index.
pub(super) struct GenRecord<'a> {
    pub(super) pid: &'a [i32],
    pub(super) status: &'a [i32],
    pub(super) m1: &'a [i32],
    pub(super) m2: &'a [i32],
    pub(super) d1: &'a [i32],
    pub(super) d2: &'a [i32],
    pub(super) charge: &'a [i32],
    /// Px, Py, Pz, E, PT, Eta, Phi, Mass.
    pub(super) f32: [&'a [f32]; 8],
}

impl<'a> GenRecord<'a> {
    fn of(inputs: &'a Inputs, row: usize) -> Self {
        Self::from_columns(
            inputs.gen_i32.map(|c| c.event(row)),
            inputs.gen_f32.map(|c| c.event(row)),
        )
    }

    /// A record from its integer columns (PID, Status, M1, M2, D1, D2, Charge) and its float
    /// ones (Px, Py, Pz, E, PT, Eta, Phi, Mass).
    pub(super) fn from_columns(i32s: [&'a [i32]; 7], f32: [&'a [f32]; 8]) -> Self {
        let [pid, status, m1, m2, d1, d2, charge] = i32s;
        GenRecord {
            pid,
            status,
            m1,
            m2,
            d1,
            d2,
            charge,
            f32,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.pid.len()
    }

    /// (Px, Py, Pz, E, PT, Eta, Phi, Mass) of particle `i`.
    fn value(&self, k: usize, i: usize) -> f64 {
        self.f32[k][i].into()
    }

    fn p4(&self, i: usize) -> P4 {
        let v = |k| self.value(k, i);
        P4 {
            px: v(0),
            py: v(1),
            pz: v(2),
            e: v(3),
        }
    }

    /// An index stored in the record, if it points at a particle.
    pub(super) fn index(&self, raw: i32) -> Option<usize> {
        usize::try_from(raw).ok().filter(|&i| i < self.len())
    }

    /// The daughters `D1..=D2` (only `D1` when `D2` is before it) that are in the record.
    pub(super) fn daughters(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.in_record(self.d1[i], self.d2[i].max(self.d1[i]))
    }

    /// The particles `D1..=D2` as the ghost matcher's loops visit them: none when `D2` is
    /// before `D1`, and only those that are in the record.
    pub(super) fn daughter_range(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.in_record(self.d1[i], self.d2[i])
    }

    /// The indices `first..=last` that are in the record (a damaged range of billions costs
    /// no more than the record's length).
    fn in_record(&self, first: i32, last: i32) -> impl Iterator<Item = usize> + '_ {
        let end = i32::try_from(self.len()).unwrap_or(i32::MAX) - 1;
        (first.max(0)..=last.min(end)).filter_map(|d| self.index(d))
    }
}

/// A b hadron by its PDG id: the hundreds or thousands digit is 5 (mesons, baryons, onia).
fn is_b_hadron(pid: i32) -> bool {
    let a = pid.unsigned_abs();
    (a / 100) % 10 == 5 || (a / 1000) % 10 == 5
}

/// The stored particles (`gen_parts`) into the `genpart_*` columns.
fn gen_parts(record: &GenRecord, stored: &[usize], out: &mut Columns) {
    for &i in stored {
        // GENPART_F32's order (pt, eta, phi, energy) in the record's members
        for (col, k) in out.genpart_f32.iter_mut().zip([4, 5, 6, 3]) {
            col.push(record.value(k, i) as f32);
        }
        out.genpart_pid.push(record.pid[i]);
    }
    out.genpart_f32
        .iter_mut()
        .for_each(JaggedBuilder::end_event);
    out.genpart_pid.end_event();
}

/// The indices of `gen_higgs1` and `gen_higgs2`: the first two Higgs bosons of the hard
/// process in index order (NTUPLER.md §8), if there are two.
fn higgs_indices(record: &GenRecord) -> Option<[usize; 2]> {
    let mut found = (0..record.len())
        .filter(|&i| HIGGS_PIDS.contains(&record.pid[i].abs()) && record.status[i] == HARD_STATUS);
    Some([found.next()?, found.next()?])
}

/// `gen_higgs1/2` (pt, eta, phi, mass) and `gen_dihiggs_mass`, `gen_dihiggs_HT`, in
/// [`EVENT_F32`] order, for the `pair` of [`higgs_indices`]; zeros without one.
fn higgs_pair(record: &GenRecord, pair: Option<[usize; 2]>) -> [f64; 10] {
    let Some([a, b]) = pair else {
        return [0.0; 10];
    };
    let v = |k, i| record.value(k, i);
    [
        v(4, a),
        v(5, a),
        v(6, a),
        v(7, a),
        v(4, b),
        v(5, b),
        v(6, b),
        v(7, b),
        record.p4(a).add(record.p4(b)).mass(),
        v(4, a) + v(4, b),
    ]
}

/// The event's b hadrons into the `gen_bhadron_*` columns.
fn b_hadrons(record: &GenRecord, out: &mut Columns) {
    for i in 0..record.len() {
        let last = is_b_hadron(record.pid[i])
            && record.value(4, i) > 0.0
            && !record.daughters(i).any(|d| is_b_hadron(record.pid[d]));
        if !last {
            continue;
        }
        // BHADRON_F32's order (px, py, pz, energy, mass, pt, eta, phi) in the record's members
        for (col, k) in out.bhadron_f32.iter_mut().zip([0, 1, 2, 3, 7, 4, 5, 6]) {
            col.push(record.value(k, i) as f32);
        }
        out.bhadron_i32[0].push(i32::from(from_higgs(record, i)));
        out.bhadron_i32[1].push(record.charge[i]);
        out.bhadron_i32[2].push(record.pid[i]);
    }
    out.bhadron_f32
        .iter_mut()
        .for_each(JaggedBuilder::end_event);
    out.bhadron_i32
        .iter_mut()
        .for_each(JaggedBuilder::end_event);
}

/// Whether a chain of mothers from particle `start` reaches a Higgs boson whose particle just
/// below it on the chain is a b quark. Depth first, mother M1 before M2 (M2 only when it is
/// another particle), no particle twice on one chain, a chain ends at its first Higgs, and at
/// most [`MAX_POPS`] chains are taken from the stack (NTUPLER.md §8).
fn from_higgs(record: &GenRecord, start: usize) -> bool {
    let mut stack = vec![vec![start]];
    let mut pops = 0;
    while let Some(chain) = stack.pop() {
        pops += 1;
        if pops > MAX_POPS {
            return false;
        }
        let here = chain[chain.len() - 1];
        if HIGGS_PIDS.contains(&record.pid[here].abs()) {
            if chain.len() >= 2 && record.pid[chain[chain.len() - 2]].abs() == 5 {
                return true;
            }
            continue;
        }
        let m1 = record.index(record.m1[here]);
        let m2 = record.index(record.m2[here]).filter(|&m| Some(m) != m1);
        for mother in [m2, m1].into_iter().flatten() {
            if !chain.contains(&mother) {
                let mut next = chain.clone();
                next.push(mother);
                stack.push(next);
            }
        }
    }
    false
}
