//! `part_label` and `part_fjlabel`: which stored Delphes jet holds each candidate, as the
//! paper's ntupler finds it (`shared/reference/NTUPLER.md` §3): the index, in branch order, of
//! the jet of the collection whose `Constituents` (a `TRefArray`) refer to the candidate, the
//! last such jet when several do, and −1 when none does. A reference is matched by the
//! candidate's unique id (`ParticleFlowCandidate.fUniqueID`), which is what a `TRef` stores.

use hh4b_framework::ModuleError;
use hh4b_framework::arrow::datatypes::UInt32Type;
use hh4b_framework::batch::EventBatch;
use hh4b_framework::jagged::Nested;
use std::collections::HashMap;

/// The branch of the candidates' unique ids.
pub(super) const CANDIDATE_IDS: &str = "ParticleFlowCandidate.fUniqueID";

/// A label column and the jet collection it comes from.
#[derive(Debug, Clone)]
pub(super) struct JetLabel {
    /// The output column (`part_label`, `part_fjlabel`).
    pub(super) column: &'static str,
    /// The prefix of the collection's own columns (`jet`, `fj`: `stored_jets`).
    pub(super) prefix: &'static str,
    /// The Delphes collection (`JetPUPPI`, `JetPUPPIAK8`).
    pub(super) collection: String,
}

impl JetLabel {
    /// The `TRefArray` branch read for it.
    pub(super) fn branch(&self) -> String {
        format!("{}.Constituents", self.collection)
    }
}

/// One collection's constituents in a batch: per event, its jets; per jet, the unique ids of
/// what it holds.
pub(super) struct Constituents<'a>(Nested<'a, u32>);

impl<'a> Constituents<'a> {
    /// The constituents of `label`'s collection in `batch`.
    pub(super) fn of(batch: &'a EventBatch, label: &JetLabel) -> Result<Self, ModuleError> {
        Ok(Constituents(batch.nested::<UInt32Type>(&label.branch())?))
    }

    /// The unique ids each jet of event `row` holds, jet by jet.
    pub(super) fn jets(&self, row: usize) -> impl Iterator<Item = &'a [u32]> + '_ {
        self.0.objects(row)
    }

    /// Unique id → the index of the last jet of event `row` that holds it.
    pub(super) fn owners(&self, row: usize) -> HashMap<u32, i32> {
        let mut owners = HashMap::new();
        for (index, ids) in self.jets(row).enumerate() {
            for &id in ids {
                owners.insert(id, index as i32);
            }
        }
        owners
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::{Array, ListArray, RecordBatch, UInt32Array};
    use hh4b_framework::arrow::buffer::OffsetBuffer;
    use hh4b_framework::arrow::datatypes::{DataType, Field, Schema};
    use std::sync::Arc;

    /// A batch with one `Fat.Constituents` column of `events`, each a list of jets' ids.
    fn batch(events: &[&[&[u32]]]) -> RecordBatch {
        let jets: Vec<&[u32]> = events.iter().flat_map(|e| e.iter().copied()).collect();
        let ids = UInt32Array::from(jets.concat());
        let item = Arc::new(Field::new("item", DataType::UInt32, false));
        let jets_list = ListArray::new(
            item,
            OffsetBuffer::from_lengths(jets.iter().map(|j| j.len())),
            Arc::new(ids),
            None,
        );
        let item = Arc::new(Field::new("item", jets_list.data_type().clone(), false));
        let events = ListArray::new(
            item,
            OffsetBuffer::from_lengths(events.iter().map(|e| e.len())),
            Arc::new(jets_list),
            None,
        );
        let field = Field::new("Fat.Constituents", events.data_type().clone(), false);
        RecordBatch::try_new(Arc::new(Schema::new(vec![field])), vec![Arc::new(events)]).unwrap()
    }

    fn label() -> JetLabel {
        JetLabel {
            column: "part_fjlabel",
            prefix: "fj",
            collection: "Fat".into(),
        }
    }

    #[test]
    fn the_last_jet_that_holds_an_id_owns_it_and_events_do_not_mix() {
        let b = batch(&[&[&[5, 6], &[6, 7]], &[], &[&[5]]]);
        let b = EventBatch::from_record_batch(&b);
        let c = Constituents::of(&b, &label()).unwrap();
        let owners = c.owners(0);
        assert_eq!((owners[&5], owners[&6], owners[&7]), (0, 1, 1));
        assert_eq!(owners.len(), 3);
        assert!(c.owners(1).is_empty());
        assert_eq!(c.owners(2)[&5], 0, "event 2's jets are indexed from 0");
    }

    #[test]
    fn a_column_of_another_type_is_named() {
        let ids = ListArray::from_iter_primitive::<UInt32Type, _, _>([Some([Some(1)])]);
        let field = Field::new("Fat.Constituents", ids.data_type().clone(), false);
        let b =
            RecordBatch::try_new(Arc::new(Schema::new(vec![field])), vec![Arc::new(ids)]).unwrap();
        let b = EventBatch::from_record_batch(&b);
        let e = Constituents::of(&b, &label()).err().unwrap().to_string();
        assert!(e.contains("'Fat.Constituents'"), "{e}");
    }
}
