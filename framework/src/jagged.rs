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
