//! The output columns: their names, types and order (the schema), and a builder that turns
//! events into Arrow arrays straight from `Vec`s and offsets.

use std::sync::{Arc, OnceLock};

use arrow_array::{
    ArrayRef, Float32Array, Int32Array, Int64Array, ListArray, RecordBatch, StringArray,
};
use arrow_buffer::{OffsetBuffer, ScalarBuffer};
use arrow_schema::{DataType, Field, Schema, SchemaRef};

use crate::ToyError;
use crate::constants::NO_BOSON;
use crate::event::{Event, HeavyHadron};
use crate::kinematics::{FourVec, wrap_phi};
use crate::process::Process;

/// Per-event Float32 columns, in order (after `event`, `process`, `process_index`, `weight`).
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
    "gen_dihiggs_pt",
];

/// Per-particle List<Float32> columns.
const PARTICLE_F32: [&str; 16] = [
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
    "gen_part_displacement",
];

/// Per-particle List<Int32> columns.
const PARTICLE_I32: [&str; 4] = [
    "part_charge",
    "part_pid",
    "gen_part_parton",
    "gen_part_origin",
];

/// Per-parton List<Float32> columns.
const PARTON_F32: [&str; 4] = [
    "gen_parton_px",
    "gen_parton_py",
    "gen_parton_pz",
    "gen_parton_energy",
];

/// Per-parton List<Int32> columns.
const PARTON_I32: [&str; 2] = ["gen_parton_pdgid", "gen_parton_mother"];

/// Per-hadron List<Float32> columns of the B hadrons (flight: 3D decay length, mm).
const BHADRON_F32: [&str; 5] = [
    "gen_bhadron_px",
    "gen_bhadron_py",
    "gen_bhadron_pz",
    "gen_bhadron_energy",
    "gen_bhadron_flight",
];

/// Per-hadron List<Int32> columns of the B hadrons.
const BHADRON_I32: [&str; 1] = ["gen_bhadron_parton"];

/// The same for the D hadrons from c quarks.
const CHADRON_F32: [&str; 5] = [
    "gen_chadron_px",
    "gen_chadron_py",
    "gen_chadron_pz",
    "gen_chadron_energy",
    "gen_chadron_flight",
];

/// Per-hadron List<Int32> columns of the D hadrons.
const CHADRON_I32: [&str; 1] = ["gen_chadron_parton"];

/// The list-column groups in schema order: (Float32 names, Int32 names) sharing one offsets.
const GROUPS: [(&[&str], &[&str]); 4] = [
    (&PARTICLE_F32, &PARTICLE_I32),
    (&PARTON_F32, &PARTON_I32),
    (&BHADRON_F32, &BHADRON_I32),
    (&CHADRON_F32, &CHADRON_I32),
];

/// The item field of every list column.
fn item(data_type: DataType) -> Arc<Field> {
    Arc::new(Field::new("item", data_type, false))
}

/// The fixed schema of every batch (built once).
pub fn schema() -> SchemaRef {
    static SCHEMA: OnceLock<SchemaRef> = OnceLock::new();
    SCHEMA
        .get_or_init(|| {
            let scalar = |name: &str, t: DataType| Field::new(name, t, false);
            let list = |name: &str, t: DataType| Field::new(name, DataType::List(item(t)), false);
            let mut fields = vec![
                scalar("event", DataType::Int64),
                scalar("process", DataType::Utf8),
                scalar("process_index", DataType::Int32),
                scalar("weight", DataType::Float32),
            ];
            fields.extend(EVENT_F32.iter().map(|n| scalar(n, DataType::Float32)));
            for (floats, ints) in GROUPS {
                fields.extend(floats.iter().map(|n| list(n, DataType::Float32)));
                fields.extend(ints.iter().map(|n| list(n, DataType::Int32)));
            }
            Arc::new(Schema::new(fields))
        })
        .clone()
}

/// A group of list columns sharing one offsets buffer (one entry per object of an event).
struct Jagged<const F: usize, const I: usize> {
    floats: [Vec<f32>; F],
    ints: [Vec<i32>; I],
    offsets: Vec<i32>,
}

impl<const F: usize, const I: usize> Jagged<F, I> {
    fn with_capacity(events: usize, objects: usize) -> Self {
        let mut offsets = Vec::with_capacity(events + 1);
        offsets.push(0);
        Jagged {
            floats: std::array::from_fn(|_| Vec::with_capacity(objects)),
            ints: std::array::from_fn(|_| Vec::with_capacity(objects)),
            offsets,
        }
    }

    fn push(&mut self, f: [f32; F], i: [i32; I]) {
        for (col, v) in self.floats.iter_mut().zip(f) {
            col.push(v);
        }
        for (col, v) in self.ints.iter_mut().zip(i) {
            col.push(v);
        }
    }

    /// Closes the current event's list.
    fn end_event(&mut self) -> Result<(), ToyError> {
        let len = i32::try_from(self.floats.first().map_or(self.ints[0].len(), Vec::len))
            .map_err(|_| ToyError::BatchTooLarge)?;
        self.offsets.push(len);
        Ok(())
    }

    /// The list arrays: the float columns, then the int columns.
    fn finish(self, out: &mut Vec<ArrayRef>) -> Result<(), ToyError> {
        let offsets = OffsetBuffer::new(ScalarBuffer::from(self.offsets));
        for values in self.floats {
            let values: ArrayRef = Arc::new(Float32Array::from(values));
            let list = ListArray::try_new(item(DataType::Float32), offsets.clone(), values, None)?;
            out.push(Arc::new(list));
        }
        for values in self.ints {
            let values: ArrayRef = Arc::new(Int32Array::from(values));
            let list = ListArray::try_new(item(DataType::Int32), offsets.clone(), values, None)?;
            out.push(Arc::new(list));
        }
        Ok(())
    }
}

/// Accumulates events of one process into the columns of a batch.
pub struct BatchBuilder {
    process: Process,
    event: Vec<i64>,
    scalars: [Vec<f32>; EVENT_F32.len()],
    particles: Jagged<{ PARTICLE_F32.len() }, { PARTICLE_I32.len() }>,
    partons: Jagged<{ PARTON_F32.len() }, { PARTON_I32.len() }>,
    b_hadrons: Jagged<{ BHADRON_F32.len() }, { BHADRON_I32.len() }>,
    c_hadrons: Jagged<{ CHADRON_F32.len() }, { CHADRON_I32.len() }>,
}

/// Truth columns (pt, eta, phi, mass) of a boson.
fn boson_columns(p: FourVec) -> [f32; 4] {
    [p.pt(), p.eta(), p.phi(), p.m()].map(|x| x as f32)
}

/// One row of the heavy-hadron columns.
fn hadron_row(h: &HeavyHadron) -> ([f32; 5], [i32; 1]) {
    let p = h.p;
    (
        [p.px, p.py, p.pz, p.e, h.flight].map(|x| x as f32),
        [h.parton],
    )
}

impl BatchBuilder {
    /// A builder for `events` events of `process`.
    pub fn new(process: Process, events: usize) -> Self {
        // Typical sizes: ~250 particles, ~6 partons, ~4 heavy hadrons per event.
        BatchBuilder {
            process,
            event: Vec::with_capacity(events),
            scalars: std::array::from_fn(|_| Vec::with_capacity(events)),
            particles: Jagged::with_capacity(events, events * 300),
            partons: Jagged::with_capacity(events, events * 8),
            b_hadrons: Jagged::with_capacity(events, events * 4),
            c_hadrons: Jagged::with_capacity(events, events * 2),
        }
    }

    /// Appends event number `number`.
    pub fn push(&mut self, number: i64, ev: &Event) -> Result<(), ToyError> {
        let sum = ev.particles.iter().fold(FourVec::default(), |s, p| s + p.p);
        let ht: f64 = ev.particles.iter().map(|p| p.p.pt()).sum();
        let (sum_eta, sum_phi) = (sum.eta(), sum.phi());
        for p in &ev.particles {
            let q = p.p;
            let (pt, eta, phi) = (q.pt(), q.eta(), q.phi());
            let deta = eta - sum_eta;
            let dphi = wrap_phi(phi - sum_phi);
            let floats = [
                q.px,
                q.py,
                q.pz,
                q.e,
                q.m(),
                pt,
                eta,
                phi,
                p.d0,
                p.d0err,
                p.dz,
                p.dzerr,
                deta,
                dphi,
                (deta * deta + dphi * dphi).sqrt(),
                p.displacement(),
            ];
            self.particles.push(
                floats.map(|x| x as f32),
                [p.charge, p.pid, p.parton, p.origin],
            );
        }
        self.particles.end_event()?;
        for parton in &ev.partons {
            let q = parton.p;
            let floats = [q.px, q.py, q.pz, q.e].map(|x| x as f32);
            self.partons.push(floats, [parton.pdg, parton.mother]);
        }
        self.partons.end_event()?;
        for (hadrons, out) in [
            (&ev.b_hadrons, &mut self.b_hadrons),
            (&ev.c_hadrons, &mut self.c_hadrons),
        ] {
            for h in hadrons {
                let (f, i) = hadron_row(h);
                out.push(f, i);
            }
            out.end_event()?;
        }

        let (h1, h2, pair) = match ev.resonances.as_slice() {
            [a, b] if self.process.has_boson_pair() => {
                let pair = *a + *b;
                (
                    boson_columns(*a),
                    boson_columns(*b),
                    [pair.m(), pair.pt()].map(|x| x as f32),
                )
            }
            _ => {
                let none = NO_BOSON as f32;
                ([none; 4], [none; 4], [none; 2])
            }
        };
        let sums = [sum.m(), ht, sum.pt(), sum_eta, sum_phi, sum.e].map(|x| x as f32);
        let row = sums.iter().chain(&h1).chain(&h2).chain(&pair);
        for (col, v) in self.scalars.iter_mut().zip(row) {
            col.push(*v);
        }
        self.event.push(number);
        Ok(())
    }

    /// The finished batch, columns in `schema()` order.
    pub fn finish(self) -> Result<RecordBatch, ToyError> {
        let n = self.event.len();
        let mut columns: Vec<ArrayRef> = vec![
            Arc::new(Int64Array::from(self.event)),
            Arc::new(StringArray::from(vec![self.process.name(); n])),
            Arc::new(Int32Array::from(vec![self.process.index(); n])),
            Arc::new(Float32Array::from(vec![1.0f32; n])),
        ];
        for col in self.scalars {
            columns.push(Arc::new(Float32Array::from(col)));
        }
        self.particles.finish(&mut columns)?;
        self.partons.finish(&mut columns)?;
        self.b_hadrons.finish(&mut columns)?;
        self.c_hadrons.finish(&mut columns)?;
        Ok(RecordBatch::try_new(schema(), columns)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_are_unique_and_gen_truth_is_prefixed() {
        let schema = schema();
        let mut names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        let n = names.len();
        assert!(
            names
                .iter()
                .all(|n| !n.starts_with("gen") || n.starts_with("gen_"))
        );
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
    }
}
