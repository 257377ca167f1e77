//! A collection member that holds a list per object, as the ROOT reader gives it
//! (`List<List<T>>`: per event its objects, per object its values): a `TRefArray` member's
//! unique ids (`Jet.Constituents`), a `TLorentzVector` array's components
//! (`Jet.SoftDroppedP4[5]`).

use hh4b_framework::ModuleError;
use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::arrow::datatypes::{ArrowNativeType, ArrowPrimitiveType};
use hh4b_framework::batch::EventBatch;
use hh4b_framework::jagged::Jagged;

/// One such member in a batch, viewed without copying.
pub(super) struct PerObject<'a, T> {
    /// Object offsets per event (events + 1).
    objects: &'a [i32],
    /// Each object's values (the collection's objects of all events, one after another).
    values: Jagged<'a, T>,
}

impl<'a, T: ArrowNativeType> PerObject<'a, T> {
    /// Column `name` of `batch`; `what` says what it should be in the error if it is not a
    /// list of lists of `P` (`a TRefArray member (List<List<UInt32>>)`).
    pub(super) fn of<P: ArrowPrimitiveType<Native = T>>(
        batch: &'a EventBatch,
        name: &str,
        what: &str,
    ) -> Result<Self, ModuleError> {
        let wrong = || ModuleError::batch(format!("column '{name}' is not {what}"));
        let events = batch.column(name)?.as_list_opt::<i32>().ok_or_else(wrong)?;
        if events.null_count() > 0 {
            return Err(wrong());
        }
        Ok(PerObject {
            objects: events.value_offsets(),
            values: Jagged::new::<P>(name, events.values().as_ref())?,
        })
    }

    /// The number of objects of event `row`.
    pub(super) fn count(&self, row: usize) -> usize {
        (self.objects[row + 1] - self.objects[row]) as usize
    }

    /// The values of each object of event `row`, object by object.
    pub(super) fn objects(&self, row: usize) -> impl Iterator<Item = &'a [T]> + '_ {
        let (first, end) = (self.objects[row] as usize, self.objects[row + 1] as usize);
        (first..end).map(|object| self.values.event(object))
    }
}
