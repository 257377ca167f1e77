//! Zero-copy access to jagged (per-event list) columns, and a fast builder for new ones.

use crate::column::item_field;
use crate::error::ColumnError;
use arrow::array::{Array, ArrayRef, ArrowPrimitiveType, ListArray, PrimitiveArray};
use arrow::buffer::{NullBuffer, OffsetBuffer, ScalarBuffer};
use std::sync::Arc;

/// A read-only view of a `List<primitive>` column: one slice of values per event.
///
/// Holds borrowed offsets and values, so reading particles costs no copy.
#[derive(Debug, Clone, Copy)]
pub struct Jagged<'a, T> {
    offsets: &'a [i32],
    values: &'a [T],
    nulls: Option<&'a NullBuffer>,
}

impl<'a, T: arrow::datatypes::ArrowNativeType> Jagged<'a, T> {
    /// Views `array` as a jagged column of `P` values; `name` is used in errors.
    pub fn new<P: ArrowPrimitiveType<Native = T>>(
        name: &str,
        array: &'a dyn Array,
    ) -> Result<Self, ColumnError> {
        let wrong = || ColumnError::WrongType {
            name: name.to_string(),
            expected: format!("List<{}>", P::DATA_TYPE),
            found: crate::column::type_name(array.data_type()),
        };
        let list = array
            .as_any()
            .downcast_ref::<ListArray>()
            .ok_or_else(wrong)?;
        let values = list
            .values()
            .as_any()
            .downcast_ref::<PrimitiveArray<P>>()
            .ok_or_else(wrong)?;
        if values.null_count() > 0 {
            return Err(ColumnError::NullValues(name.to_string()));
        }
        Ok(Jagged {
            offsets: list.value_offsets(),
            values: values.values().as_ref(),
            nulls: list.nulls(),
        })
    }

    /// Number of events.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether there are no events.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of event `i` (empty for a null entry).
    pub fn event(&self, i: usize) -> &'a [T] {
        if self.nulls.is_some_and(|n| n.is_null(i)) {
            return &[];
        }
        &self.values[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of values of event `i`.
    pub fn count(&self, i: usize) -> usize {
        self.event(i).len()
    }

    /// Iterates over the events' slices.
    pub fn iter(&self) -> impl Iterator<Item = &'a [T]> + '_ {
        (0..self.len()).map(|i| self.event(i))
    }
}

/// Builds a `List<P>` column event by event from flat values and offsets.
#[derive(Debug)]
pub struct JaggedBuilder<P: ArrowPrimitiveType> {
    offsets: Vec<i32>,
    values: Vec<P::Native>,
}

impl<P: ArrowPrimitiveType> Default for JaggedBuilder<P> {
    fn default() -> Self {
        Self::with_capacity(0, 0)
    }
}

impl<P: ArrowPrimitiveType> JaggedBuilder<P> {
    /// A builder with room for `events` events and `values` values.
    pub fn with_capacity(events: usize, values: usize) -> Self {
        let mut offsets = Vec::with_capacity(events + 1);
        offsets.push(0);
        JaggedBuilder {
            offsets,
            values: Vec::with_capacity(values),
        }
    }

    /// Appends one value to the current event.
    pub fn push(&mut self, value: P::Native) {
        self.values.push(value);
    }

    /// Closes the current event.
    pub fn end_event(&mut self) {
        self.offsets.push(self.values.len() as i32);
    }

    /// Appends a whole event.
    pub fn push_event(&mut self, values: &[P::Native]) {
        self.values.extend_from_slice(values);
        self.end_event();
    }

    /// The finished `List<P>` array.
    pub fn finish(self) -> ArrayRef {
        let values = PrimitiveArray::<P>::new(ScalarBuffer::from(self.values), None);
        let offsets = OffsetBuffer::new(ScalarBuffer::from(self.offsets));
        Arc::new(ListArray::new(
            item_field(P::DATA_TYPE),
            offsets,
            Arc::new(values),
            None,
        ))
    }
}

/// A read-only view of a `List<List<primitive>>` column: per event its objects, per object
/// its values (a Delphes jet's constituent references, a per-jet list of particle indices).
#[derive(Debug, Clone, Copy)]
pub struct Nested<'a, T> {
    /// Object offsets per event (events + 1).
    objects: &'a [i32],
    /// Each object's values (the objects of all events, one after another).
    values: Jagged<'a, T>,
}

impl<'a, T: arrow::datatypes::ArrowNativeType> Nested<'a, T> {
    /// Views `array` as a nested column of `P` values; `name` is used in errors. A null event
    /// or object is an error (no reader of objects has a meaning for it).
    pub fn new<P: ArrowPrimitiveType<Native = T>>(
        name: &str,
        array: &'a dyn Array,
    ) -> Result<Self, ColumnError> {
        let wrong = || ColumnError::WrongType {
            name: name.to_string(),
            expected: format!("List<List<{}>>", P::DATA_TYPE),
            found: crate::column::type_name(array.data_type()),
        };
        let events = array
            .as_any()
            .downcast_ref::<ListArray>()
            .ok_or_else(wrong)?;
        let values = Jagged::new::<P>(name, events.values().as_ref()).map_err(|e| match e {
            ColumnError::WrongType { .. } => wrong(),
            e => e,
        })?;
        if events.null_count() > 0 || values.nulls.is_some_and(|n| n.null_count() > 0) {
            return Err(ColumnError::NullValues(name.to_string()));
        }
        Ok(Nested {
            objects: events.value_offsets(),
            values,
        })
    }

    /// Number of events.
    pub fn len(&self) -> usize {
        self.objects.len() - 1
    }

    /// Whether there are no events.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The number of objects of event `row`.
    pub fn count(&self, row: usize) -> usize {
        (self.objects[row + 1] - self.objects[row]) as usize
    }

    /// The values of each object of event `row`, object by object.
    pub fn objects(&self, row: usize) -> impl Iterator<Item = &'a [T]> + '_ {
        let (first, end) = (self.objects[row] as usize, self.objects[row + 1] as usize);
        (first..end).map(|object| self.values.event(object))
    }
}

/// Builds a `List<List<P>>` column event by event, object by object.
#[derive(Debug)]
pub struct NestedBuilder<P: ArrowPrimitiveType> {
    /// Object offsets per event.
    objects: Vec<i32>,
    /// The objects' values, one "event" of this builder per object.
    values: JaggedBuilder<P>,
    /// Objects closed so far.
    closed: i32,
}

impl<P: ArrowPrimitiveType> Default for NestedBuilder<P> {
    fn default() -> Self {
        NestedBuilder {
            objects: vec![0],
            values: JaggedBuilder::default(),
            closed: 0,
        }
    }
}

impl<P: ArrowPrimitiveType> NestedBuilder<P> {
    /// Appends a whole object (its values) to the current event.
    pub fn push_object(&mut self, values: impl IntoIterator<Item = P::Native>) {
        values.into_iter().for_each(|v| self.values.push(v));
        self.values.end_event();
        self.closed += 1;
    }

    /// Closes the current event.
    pub fn end_event(&mut self) {
        self.objects.push(self.closed);
    }

    /// The finished `List<List<P>>` array.
    pub fn finish(self) -> ArrayRef {
        let values = self.values.finish();
        Arc::new(ListArray::new(
            item_field(values.data_type().clone()),
            OffsetBuffer::new(ScalarBuffer::from(self.objects)),
            values,
            None,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::datatypes::{Float32Type, Float64Type, Int32Type};

    #[test]
    fn builds_and_reads_back_without_copy() {
        let mut b = JaggedBuilder::<Float32Type>::default();
        b.push_event(&[1.0, 2.0]);
        b.end_event();
        b.push(3.0);
        b.end_event();
        let array = b.finish();
        let j = Jagged::new::<Float32Type>("x", array.as_ref()).unwrap();
        assert_eq!(j.len(), 3);
        assert_eq!(j.event(0), &[1.0, 2.0]);
        assert!(j.event(1).is_empty());
        assert_eq!(j.event(2), &[3.0]);
        // A slice of the column keeps reading the right events.
        let sliced = array.slice(1, 2);
        let j = Jagged::new::<Float32Type>("x", sliced.as_ref()).unwrap();
        assert_eq!(j.iter().collect::<Vec<_>>(), vec![&[][..], &[3.0][..]]);
    }

    #[test]
    fn nested_lists_build_and_read_back_object_by_object() {
        let mut b = NestedBuilder::<Int32Type>::default();
        b.push_object([1, 2]);
        b.push_object([]);
        b.end_event();
        b.end_event();
        b.push_object([3]);
        b.end_event();
        let array = b.finish();
        let n = Nested::new::<Int32Type>("jet_candidates", array.as_ref()).unwrap();
        assert_eq!((n.len(), n.count(0), n.count(1), n.count(2)), (3, 2, 0, 1));
        assert_eq!(n.objects(0).collect::<Vec<_>>(), [&[1, 2][..], &[]]);
        assert_eq!(n.objects(2).collect::<Vec<_>>(), [&[3][..]]);
        let sliced = array.slice(2, 1);
        let n = Nested::new::<Int32Type>("jet_candidates", sliced.as_ref()).unwrap();
        assert_eq!(n.objects(0).collect::<Vec<_>>(), [&[3][..]]);
        // A flat list is not a nested one, and the error says what was expected.
        let flat = JaggedBuilder::<Int32Type>::default().finish();
        let err = Nested::new::<Int32Type>("x", flat.as_ref()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "column 'x' is List<Int32>, expected List<List<Int32>>"
        );
    }

    #[test]
    fn wrong_value_type_is_named() {
        let mut b = JaggedBuilder::<Int32Type>::default();
        b.push_event(&[1]);
        let array = b.finish();
        let err = Jagged::new::<Float64Type>("part_pid", array.as_ref()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "column 'part_pid' is List<Int32>, expected List<Float64>"
        );
    }
}
