//! The stored Delphes jets as the paper's ntupler writes them (`shared/reference/NTUPLER.md`
//! §5, §6): every jet of the collection, in branch order, unselected, as `jet_*` (the
//! `jets` collection, JetPUPPI) or `fj_*` (the `fat_jets` one, JetPUPPIAK8): pt, eta, phi and
//! mass (the members), the energy of `SetPtEtaPhiM` of them, the number of constituents that
//! are particle-flow candidates (stored as a float, as the ntupler does), beyond the ntupler
//! `*_candidates` (per jet, the part_* indices of the candidates it holds, in its
//! `Constituents` order: what `NtupleJets` and `SophonAK4` need to tag the stored jets), for jets
//! `jet_flavor` (Delphes' `Flavor`, as an int), and for fat jets the soft-drop and trimmed
//! masses `fj_sdmass` / `fj_trmass` (`TLorentzVector::M` of the first of the jet's
//! `SoftDroppedP4[5]` / `TrimmedP4[5]`: the groomed jet; the others are its subjets).
//!
//! For jets also the ghost-matched `jet_hadronFlavor` / `jet_partonFlavor` (`ghost_flavour`).
//! Not made: the taggers' scores (the chain runs SophonAK4 on the jets it clusters).

use super::ghost_flavour::{StoredJet, ghost_flavours};
use super::jet_labels::{Constituents, JetLabel};
use super::ntupler::{GenRecord, P4};
use hh4b_framework::ModuleError;
use hh4b_framework::arrow::array::ArrayRef;
use hh4b_framework::arrow::datatypes::{
    DataType, Field, Float32Type, Float64Type, Int32Type, UInt32Type,
};
use hh4b_framework::batch::EventBatch;
use hh4b_framework::column::list_of;
use hh4b_framework::jagged::{Jagged, JaggedBuilder, Nested, NestedBuilder};
use std::collections::HashMap;

/// One of an event's particle-flow candidates: its 4-vector and, if the ntupler keeps it
/// (NTUPLER.md §2), its index among the part_* columns.
#[derive(Clone, Copy)]
pub(super) struct Candidate {
    pub(super) p4: P4,
    pub(super) part: Option<i32>,
}

/// The Float32 columns of a collection, after its prefix (`jet_pt`, `fj_pt`, ...).
const COLUMNS: [&str; 6] = ["pt", "eta", "phi", "energy", "mass", "nparticles"];
/// The members read, in [`COLUMNS`]' order of the first four.
const MEMBERS: [&str; 4] = ["PT", "Eta", "Phi", "Mass"];

/// Whether the collection's jets get a flavour column (the ntupler's AK4 jets do).
fn has_flavor(label: &JetLabel) -> bool {
    label.prefix == "jet"
}

/// The groomed jets' members of a fat-jet collection, and their mass columns.
const GROOMED: [(&str, &str); 2] = [("SoftDroppedP4[5]", "sdmass"), ("TrimmedP4[5]", "trmass")];

/// Whether the collection's jets get groomed masses (the ntupler's fat jets do).
fn has_groomed(label: &JetLabel) -> bool {
    label.prefix == "fj"
}

/// The Delphes branches read for `label`'s jets (besides its `Constituents`).
pub(super) fn branches(label: &JetLabel) -> Vec<String> {
    let groomed = GROOMED
        .iter()
        .map(|(m, _)| m)
        .filter(|_| has_groomed(label));
    let members = MEMBERS.iter().chain(has_flavor(label).then_some(&"Flavor"));
    members
        .chain(groomed)
        .map(|m| format!("{}.{m}", label.collection))
        .collect()
}

/// The columns of `label`'s jets.
pub(super) fn fields(label: &JetLabel) -> Vec<Field> {
    let list = |name: String, t| Field::new(name, list_of(t), false);
    let p = label.prefix;
    let mut fields: Vec<Field> = COLUMNS
        .iter()
        .map(|c| list(format!("{p}_{c}"), DataType::Float32))
        .collect();
    fields.push(list(format!("{p}_candidates"), list_of(DataType::Int32)));
    if has_flavor(label) {
        for c in ["flavor", "hadronFlavor", "partonFlavor"] {
            fields.push(list(format!("{p}_{c}"), DataType::Int32));
        }
    }
    if has_groomed(label) {
        fields.extend(GROOMED.map(|(_, c)| list(format!("{p}_{c}"), DataType::Float32)));
    }
    fields
}

/// One collection's jets in a batch, and the columns being filled.
pub(super) struct StoredJets<'a> {
    members: [Jagged<'a, f32>; 4],
    flavor: Option<Jagged<'a, u32>>,
    /// Per event, per jet, the components of its groomed jets (x, y, z, t of each).
    groomed: Option<[Groomed<'a>; 2]>,
    columns: [JaggedBuilder<Float32Type>; 6],
    candidates: NestedBuilder<Int32Type>,
    /// `flavor`, `hadronFlavor`, `partonFlavor`.
    flavors: [JaggedBuilder<Int32Type>; 3],
    masses: [JaggedBuilder<Float32Type>; 2],
    name: &'a str,
}

impl<'a> StoredJets<'a> {
    /// The jets of `label`'s collection in `batch`, for `rows` events.
    pub(super) fn of(
        batch: &'a EventBatch,
        label: &'a JetLabel,
        rows: usize,
    ) -> Result<Self, ModuleError> {
        let member = |m: &str| batch.jagged::<Float32Type>(&format!("{}.{m}", label.collection));
        let [pt, eta, phi, mass] = MEMBERS.map(member);
        let flavor = match has_flavor(label) {
            true => Some(batch.jagged::<UInt32Type>(&format!("{}.Flavor", label.collection))?),
            false => None,
        };
        let groomed = match has_groomed(label) {
            true => {
                let [sd, tr] =
                    GROOMED.map(|(m, _)| Groomed::of(batch, format!("{}.{m}", label.collection)));
                Some([sd?, tr?])
            }
            false => None,
        };
        Ok(StoredJets {
            members: [pt?, eta?, phi?, mass?],
            flavor,
            groomed,
            columns: std::array::from_fn(|_| JaggedBuilder::with_capacity(rows, 0)),
            candidates: NestedBuilder::default(),
            flavors: std::array::from_fn(|_| JaggedBuilder::with_capacity(rows, 0)),
            masses: std::array::from_fn(|_| JaggedBuilder::with_capacity(rows, 0)),
            name: &label.collection,
        })
    }

    /// Event `row`'s jets; `constituents` are the collection's, `candidates` the 4-vectors of
    /// all the event's particle-flow candidates by unique id, `record` its generator particles.
    pub(super) fn push_event(
        &mut self,
        row: usize,
        constituents: &Constituents,
        candidates: &HashMap<u32, Candidate>,
        record: &GenRecord,
    ) -> Result<(), ModuleError> {
        let [pt, eta, phi, mass] = self.members.each_ref().map(|m| m.event(row));
        let jets: Vec<&[u32]> = constituents.jets(row).collect();
        let flavor = self.flavor.as_ref().map(|f| f.event(row));
        let lengths = [eta.len(), phi.len(), mass.len(), jets.len()];
        let flavors_fit = flavor.is_none_or(|f| f.len() == pt.len());
        if lengths.iter().any(|&n| n != pt.len()) || !flavors_fit {
            return Err(ModuleError::event(
                row,
                format!(
                    "the {} members differ in length (a corrupt file?)",
                    self.name
                ),
            ));
        }
        for (j, ids) in jets.iter().enumerate() {
            let (pt, eta, phi, mass) = (pt[j], eta[j], phi[j], mass[j]);
            let p4 = P4::from_pt_eta_phi_m(pt.into(), eta.into(), phi.into(), mass.into());
            let nparticles = ids.iter().filter(|id| candidates.contains_key(id)).count();
            let values = [pt, eta, phi, p4.e as f32, mass, nparticles as f32];
            for (column, v) in self.columns.iter_mut().zip(values) {
                column.push(v);
            }
            let parts = ids.iter().filter_map(|id| candidates.get(id)?.part);
            self.candidates.push_object(parts);
        }
        self.columns.iter_mut().for_each(JaggedBuilder::end_event);
        self.candidates.end_event();
        if let Some(flavor) = flavor {
            // Delphes' UInt_t, written by the ntupler as an int (NTUPLER.md quirk 6).
            flavor.iter().for_each(|&f| self.flavors[0].push(f as i32));
            let stored: Vec<StoredJet> = jets
                .iter()
                .enumerate()
                .map(|(j, ids)| StoredJet {
                    eta: eta[j].into(),
                    phi: phi[j].into(),
                    constituents: ids
                        .iter()
                        .filter_map(|id| Some(candidates.get(id)?.p4))
                        .filter(|p4| !p4.is_null())
                        .collect(),
                })
                .collect();
            let flavours = ghost_flavours(&stored, record).map_err(|e| {
                ModuleError::event(row, format!("the {} ghost matching: {e}", self.name))
            })?;
            for (hadron, parton) in flavours {
                self.flavors[1].push(hadron);
                self.flavors[2].push(parton);
            }
            self.flavors.iter_mut().for_each(JaggedBuilder::end_event);
        }
        for (groomed, masses) in self.groomed.iter().flatten().zip(&mut self.masses) {
            groomed.push_masses(row, pt.len(), masses)?;
        }
        Ok(())
    }

    /// The finished columns, in [`fields`]' order.
    pub(super) fn finish(self) -> Vec<ArrayRef> {
        let mut arrays: Vec<ArrayRef> = self
            .columns
            .into_iter()
            .map(JaggedBuilder::finish)
            .collect();
        arrays.push(self.candidates.finish());
        if self.flavor.is_some() {
            arrays.extend(self.flavors.map(JaggedBuilder::finish));
        }
        if self.groomed.is_some() {
            arrays.extend(self.masses.map(JaggedBuilder::finish));
        }
        arrays
    }
}

/// A `TLorentzVector[5]` member of a collection: per jet, x, y, z, t of each vector.
struct Groomed<'a> {
    name: String,
    vectors: Nested<'a, f64>,
}

impl<'a> Groomed<'a> {
    fn of(batch: &'a EventBatch, name: String) -> Result<Self, ModuleError> {
        let vectors = batch.nested::<Float64Type>(&name)?;
        Ok(Groomed { name, vectors })
    }

    /// The masses of the first vector of each of event `row`'s `jets` jets, as
    /// `TLorentzVector::M` (negative for a spacelike vector).
    fn push_masses(
        &self,
        row: usize,
        jets: usize,
        masses: &mut JaggedBuilder<Float32Type>,
    ) -> Result<(), ModuleError> {
        let found = self.vectors.count(row);
        if found != jets {
            return Err(ModuleError::event(
                row,
                format!(
                    "{} has {found} jets, not {jets} (a corrupt file?)",
                    self.name
                ),
            ));
        }
        for vectors in self.vectors.objects(row) {
            let Some(&[x, y, z, t]) = vectors.first_chunk::<4>() else {
                return Err(ModuleError::event(
                    row,
                    format!("{}: a jet without its groomed vectors", self.name),
                ));
            };
            let m2 = t * t - (x * x + y * y + z * z);
            let m = if m2 < 0.0 { -(-m2).sqrt() } else { m2.sqrt() };
            masses.push(m as f32);
        }
        masses.end_event();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::{
        Array, AsArray, Float32Array, ListArray, RecordBatch, UInt32Array,
    };
    use hh4b_framework::arrow::buffer::OffsetBuffer;
    use hh4b_framework::arrow::datatypes::{Float32Type, Schema};
    use std::sync::Arc;

    /// An event without generator particles.
    fn no_record() -> GenRecord<'static> {
        GenRecord {
            pid: &[],
            status: &[],
            m1: &[],
            m2: &[],
            d1: &[],
            d2: &[],
            charge: &[],
            f32: [&[]; 8],
        }
    }

    fn label() -> JetLabel {
        JetLabel {
            column: "part_label",
            prefix: "jet",
            collection: "J".into(),
        }
    }

    /// One event of two jets (pt 40 and 30 GeV; flavours 5 and 0; constituents 1, 2, 9 and
    /// 3), or with `short_flavor` one flavour for the two.
    fn batch(short_flavor: bool) -> RecordBatch {
        let floats = |v: &[f32]| {
            ListArray::new(
                Arc::new(Field::new("item", DataType::Float32, false)),
                OffsetBuffer::from_lengths([v.len()]),
                Arc::new(Float32Array::from(v.to_vec())),
                None,
            )
        };
        let flavors: &[u32] = if short_flavor { &[5] } else { &[5, 0] };
        let flavor = ListArray::new(
            Arc::new(Field::new("item", DataType::UInt32, false)),
            OffsetBuffer::from_lengths([flavors.len()]),
            Arc::new(UInt32Array::from(flavors.to_vec())),
            None,
        );
        let ids = ListArray::new(
            Arc::new(Field::new("item", DataType::UInt32, false)),
            OffsetBuffer::from_lengths([3, 1]),
            Arc::new(UInt32Array::from(vec![1, 2, 9, 3])),
            None,
        );
        let constituents = ListArray::new(
            Arc::new(Field::new("item", ids.data_type().clone(), false)),
            OffsetBuffer::from_lengths([2]),
            Arc::new(ids),
            None,
        );
        let columns: Vec<(&str, ListArray)> = vec![
            ("J.PT", floats(&[40.0, 30.0])),
            ("J.Eta", floats(&[0.0, 1.0])),
            ("J.Phi", floats(&[0.5, -0.5])),
            ("J.Mass", floats(&[3.0, 4.0])),
            ("J.Flavor", flavor),
            ("J.Constituents", constituents),
        ];
        let fields: Vec<Field> = columns
            .iter()
            .map(|(n, a)| Field::new(*n, a.data_type().clone(), false))
            .collect();
        let arrays = columns
            .into_iter()
            .map(|(_, a)| Arc::new(a) as ArrayRef)
            .collect();
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).unwrap()
    }

    #[test]
    fn jets_get_their_energy_their_candidates_and_their_flavour() {
        let batch = EventBatch::from_record_batch(&batch(false));
        let label = label();
        let constituents = Constituents::of(&batch, &label).unwrap();
        let mut jets = StoredJets::of(&batch, &label, 1).unwrap();
        // Id 9 is not a particle-flow candidate of the event.
        // Candidates 1 and 3 are kept, as part_* 0 and 1; 2 is not (|eta| > 5, say).
        let candidates =
            HashMap::from([(1, Some(0)), (2, None), (3, Some(1))].map(|(id, part)| {
                let p4 = P4::from_pt_eta_phi_m(10.0 * f64::from(id), 0.1, 0.5, 0.0);
                (id, Candidate { p4, part })
            }));
        jets.push_event(0, &constituents, &candidates, &no_record())
            .unwrap();
        let arrays = jets.finish();
        let names: Vec<String> = fields(&label).iter().map(|f| f.name().clone()).collect();
        assert_eq!(
            names,
            [
                "jet_pt",
                "jet_eta",
                "jet_phi",
                "jet_energy",
                "jet_mass",
                "jet_nparticles",
                "jet_candidates",
                "jet_flavor",
                "jet_hadronFlavor",
                "jet_partonFlavor"
            ]
        );
        let values = |k: usize| -> Vec<f32> {
            let list = arrays[k].as_list::<i32>();
            list.value(0)
                .as_primitive::<Float32Type>()
                .values()
                .to_vec()
        };
        let energy_2 = ((30f64 * 1f64.cosh()).powi(2) + 16.0).sqrt() as f32;
        assert_eq!(values(3), [(1600f64 + 9.0).sqrt() as f32, energy_2]);
        assert_eq!(values(5), [2.0, 1.0]);
        let in_jets = Nested::new::<Int32Type>("jet_candidates", arrays[6].as_ref()).unwrap();
        let in_jets: Vec<&[i32]> = in_jets.objects(0).collect();
        assert_eq!(
            in_jets,
            [&[0][..], &[1]],
            "the kept candidates, as part_* indices"
        );
        let flavors = |k: usize| arrays[k].as_list::<i32>().value(0);
        assert_eq!(flavors(7).as_primitive::<Int32Type>().values(), &[5, 0]);
        // With no ghosts, light and no parton (ghost_flavour's tests have the rest).
        assert_eq!(flavors(8).as_primitive::<Int32Type>().values(), &[0, 0]);
        assert_eq!(flavors(9).as_primitive::<Int32Type>().values(), &[-1, -1]);
    }

    #[test]
    fn members_of_different_lengths_are_an_error_naming_the_collection() {
        let batch = EventBatch::from_record_batch(&batch(true));
        let label = label();
        let constituents = Constituents::of(&batch, &label).unwrap();
        let mut jets = StoredJets::of(&batch, &label, 1).unwrap();
        let err = jets
            .push_event(0, &constituents, &HashMap::new(), &no_record())
            .unwrap_err()
            .to_string();
        assert!(err.contains("the J members differ in length"), "{err}");
    }
}
