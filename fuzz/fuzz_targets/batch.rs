//! The fixed batch the weaver targets evaluate on: three events (3, 0 and 2 particles).
//! Names starting with `part_` are particle lists, `missing_*` are absent, `flag_*` are
//! booleans, anything else is a per-event float.

use hh4b_framework::arrow::array::{ArrayRef, BooleanArray, Float32Array, ListArray};
use hh4b_framework::arrow::buffer::OffsetBuffer;
use hh4b_framework::arrow::datatypes::{DataType, Field};
use std::sync::Arc;

/// Events in the batch.
pub const ROWS: usize = 3;

/// The batch's column `name`, if it has one.
pub fn lookup(name: &str) -> Option<ArrayRef> {
    if name.starts_with("missing_") {
        return None;
    }
    if name.starts_with("flag_") {
        return Some(Arc::new(BooleanArray::from(vec![true, false, true])));
    }
    if name.starts_with("part_") {
        let values = Float32Array::from(vec![1.5, -0.0, 3.0e4, -2.5, f32::MIN_POSITIVE]);
        let offsets = OffsetBuffer::from_lengths([3, 0, 2]);
        let field = Arc::new(Field::new("item", DataType::Float32, true));
        return Some(Arc::new(ListArray::new(
            field,
            offsets,
            Arc::new(values),
            None,
        )));
    }
    Some(Arc::new(Float32Array::from(vec![125.0, 0.0, -1.0])))
}
