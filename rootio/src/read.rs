//! Reading an entry range of some branches into an Arrow record batch.
//!
//! Only the baskets that overlap the range are read and uncompressed, so memory is bounded
//! by the range and the baskets' size, never the file's. Values are big-endian on disk; each
//! branch's bytes for the range are gathered, then converted in one pass.

use crate::basket::{self, Basket};
use crate::error::{Result, RootError};
use crate::layout::{Element, Layout, Shape};
use crate::lorentz::read_lorentz_vectors;
use crate::ref_array::read_ref_arrays;
use crate::tree::{BranchInfo, RootTree};
use arrow::array::{
    ArrayRef, BooleanArray, ListArray, PrimitiveArray, RecordBatch, RecordBatchOptions,
};
use arrow::buffer::{OffsetBuffer, ScalarBuffer};
use arrow::datatypes::{
    ArrowPrimitiveType, Field, Float32Type, Float64Type, Int8Type, Int16Type, Int32Type, Int64Type,
    UInt8Type, UInt16Type, UInt32Type, UInt64Type,
};
use std::sync::Arc;

/// Bytes of the header before each `std::vector` entry: byte count, version, size.
const VECTOR_HEADER: usize = 10;

/// Marks a ROOT byte count (as opposed to a class tag).
const BYTE_COUNT_FLAG: u32 = 0x4000_0000;

/// One branch's values for an entry range, still big-endian, and list offsets.
struct Gathered {
    raw: Vec<u8>,
    /// Offsets in values (entries + 1), for list columns; in objects for a `TRefArray`
    /// member.
    offsets: Option<Vec<i32>>,
    /// Offsets in values (objects + 1) of a `TRefArray` member's arrays.
    inner: Option<Vec<i32>>,
}

impl RootTree {
    /// Entries `start .. start + rows` of the given branches (indices into
    /// [`RootTree::branches`]), as one batch with the columns in that order.
    pub fn read(&self, columns: &[usize], start: u64, rows: usize) -> Result<RecordBatch> {
        let end = start + rows as u64;
        if end > self.entries() {
            return Err(RootError::file(
                self.path(),
                format!(
                    "entries {start}..{end} asked for, the tree has {}",
                    self.entries()
                ),
            ));
        }
        let schema = self.schema(columns)?;
        let arrays = columns
            .iter()
            .map(|&i| self.read_branch(&self.branches()[i], start, end))
            .collect::<Result<Vec<_>>>()?;
        let options = RecordBatchOptions::new().with_row_count(Some(rows));
        RecordBatch::try_new_with_options(schema, arrays, &options)
            .map_err(|e| RootError::file(self.path(), format!("entries {start}..{end}: {e}")))
    }

    fn read_branch(&self, b: &BranchInfo, start: u64, end: u64) -> Result<ArrayRef> {
        let fail = |m: String| RootError::branch(self.path(), &b.name, m);
        let layout = *b.layout.as_ref().map_err(|e| fail(e.clone()))?;
        let list = layout.shape != Shape::Scalar;
        let mut g = Gathered {
            raw: Vec::new(),
            offsets: list.then(|| vec![0]),
            inner: matches!(layout.shape, Shape::RefArrays | Shape::LorentzVectors(_))
                .then(|| vec![0]),
        };
        let first = b
            .baskets
            .partition_point(|k| k.first_entry + k.entries <= start);
        for k in b.baskets[first..]
            .iter()
            .take_while(|k| k.first_entry < end)
        {
            let basket = basket::read(&self.file, self.path(), k)?;
            let lo = (start.max(k.first_entry) - k.first_entry) as usize;
            let hi = (end.min(k.first_entry + k.entries) - k.first_entry) as usize;
            gather(&basket, layout, k.entries as usize, lo..hi, &mut g)
                .map_err(|m| fail(format!("basket at byte {}: {m}", k.record.seek)))?;
        }
        let mut values = values(layout.element, &g.raw);
        for offsets in [g.inner, g.offsets].into_iter().flatten() {
            let item = Arc::new(Field::new("item", values.data_type().clone(), false));
            let offsets = OffsetBuffer::new(ScalarBuffer::from(offsets));
            values = ListArray::try_new(item, offsets, values, None)
                .map(|l| Arc::new(l) as ArrayRef)
                .map_err(|e| fail(e.to_string()))?;
        }
        Ok(values)
    }
}

/// Appends the bytes of entries `range` of a basket of `entries` entries to `g`.
fn gather(
    basket: &Basket,
    layout: Layout,
    entries: usize,
    range: std::ops::Range<usize>,
    g: &mut Gathered,
) -> std::result::Result<(), String> {
    let size = layout.element.size();
    let (per_entry, header) = match layout.shape {
        Shape::Scalar => (Some(size), 0),
        // A dimension from the leaf's title: any number a damaged file writes there.
        Shape::Fixed(n) => (Some(size.saturating_mul(n)), 0),
        Shape::Counted | Shape::RefArrays | Shape::LorentzVectors(_) => (None, 0),
        Shape::Vector => (None, VECTOR_HEADER),
    };
    if let Some(per) = per_entry {
        if entries.checked_mul(per) != Some(basket.data.len()) {
            return Err(format!(
                "{} bytes for {entries} entries of {per} bytes",
                basket.data.len()
            ));
        }
        g.raw
            .extend_from_slice(&basket.data[range.start * per..range.end * per]);
        if let (Some(offsets), Shape::Fixed(n)) = (g.offsets.as_mut(), layout.shape) {
            for _ in range {
                push_count(offsets, n)?;
            }
        }
        return Ok(());
    }
    let starts = basket
        .offsets
        .as_ref()
        .ok_or("no entry offsets in a basket of variable-size entries")?;
    let offsets = g
        .offsets
        .as_mut()
        .ok_or("internal: a list column without offsets")?;
    for i in range {
        let entry = &basket.data[starts[i]..starts[i + 1]];
        let raw = &mut g.raw;
        let count = match (layout.shape, g.inner.as_mut()) {
            (Shape::RefArrays, Some(inner)) => ref_arrays(i, entry, raw, inner)?,
            (Shape::LorentzVectors(per_object), Some(inner)) => {
                lorentz_objects(i, entry, per_object, raw, inner)?
            }
            _ => numbers(i, entry, header, size, raw)?,
        };
        push_count(offsets, count)?;
    }
    Ok(())
}

/// The ids of a `TRefArray` member's entry `i` appended to `raw`, and each object's count to
/// `inner`; returns the number of objects.
fn ref_arrays(
    i: usize,
    entry: &[u8],
    raw: &mut Vec<u8>,
    inner: &mut Vec<i32>,
) -> std::result::Result<usize, String> {
    read_ref_arrays(entry, |ids| {
        raw.extend_from_slice(ids);
        push_count(inner, ids.len() / 4)
    })
    .map_err(|m| format!("entry {i}: {m}"))
}

/// The components of a `TLorentzVector` member's entry `i` (`per_object` vectors an object)
/// appended to `raw`, and each object's count to `inner`; returns the number of objects.
fn lorentz_objects(
    i: usize,
    entry: &[u8],
    per_object: usize,
    raw: &mut Vec<u8>,
    inner: &mut Vec<i32>,
) -> std::result::Result<usize, String> {
    let vectors = read_lorentz_vectors(entry, |xyzt| {
        xyzt.iter().for_each(|v| raw.extend_from_slice(v));
    })
    .map_err(|m| format!("entry {i}: {m}"))?;
    if vectors % per_object != 0 {
        return Err(format!(
            "entry {i}: {vectors} vectors, not a whole number of objects of {per_object}"
        ));
    }
    for _ in 0..vectors / per_object {
        push_count(inner, 4 * per_object)?;
    }
    Ok(vectors / per_object)
}

/// The values of variable-size entry `i` of numbers (after a `std::vector`'s header of
/// `header` bytes, if any) appended to `raw`; returns their number.
fn numbers(
    i: usize,
    entry: &[u8],
    header: usize,
    size: usize,
    raw: &mut Vec<u8>,
) -> std::result::Result<usize, String> {
    let body = entry
        .get(header..)
        .ok_or_else(|| format!("entry {i} has {} bytes, less than its header", entry.len()))?;
    if body.len() % size != 0 {
        return Err(format!(
            "entry {i} has {} bytes, not a whole number of values",
            body.len()
        ));
    }
    let n = body.len() / size;
    if header > 0 {
        check_vector_header(entry, n).map_err(|m| format!("entry {i}: {m}"))?;
    }
    raw.extend_from_slice(body);
    Ok(n)
}

/// A `std::vector` entry starts with its byte count (flagged) and its number of values.
fn check_vector_header(entry: &[u8], n: usize) -> std::result::Result<(), String> {
    let word =
        |at: usize| u32::from_be_bytes([entry[at], entry[at + 1], entry[at + 2], entry[at + 3]]);
    let (count, size) = (word(0), word(6) as usize);
    if count & BYTE_COUNT_FLAG == 0
        || (count & !BYTE_COUNT_FLAG) as usize + 4 != entry.len()
        || size != n
    {
        return Err(format!(
            "not a std::vector of {n} values (header {:02x?})",
            &entry[..VECTOR_HEADER]
        ));
    }
    Ok(())
}

fn push_count(offsets: &mut Vec<i32>, n: usize) -> std::result::Result<(), String> {
    let last = *offsets.last().unwrap_or(&0);
    let next = i32::try_from(n)
        .ok()
        .and_then(|n| last.checked_add(n))
        .ok_or("more than 2^31 values in one batch: use a smaller batch_size")?;
    offsets.push(next);
    Ok(())
}

/// Big-endian values into an Arrow array of the element type.
fn values(element: Element, raw: &[u8]) -> ArrayRef {
    match element {
        Element::Bool => Arc::new(BooleanArray::from(
            raw.iter().map(|&b| b != 0).collect::<Vec<_>>(),
        )),
        Element::I8 => primitive::<Int8Type, 1>(raw, i8::from_be_bytes),
        Element::U8 => primitive::<UInt8Type, 1>(raw, u8::from_be_bytes),
        Element::I16 => primitive::<Int16Type, 2>(raw, i16::from_be_bytes),
        Element::U16 => primitive::<UInt16Type, 2>(raw, u16::from_be_bytes),
        Element::I32 => primitive::<Int32Type, 4>(raw, i32::from_be_bytes),
        Element::U32 => primitive::<UInt32Type, 4>(raw, u32::from_be_bytes),
        Element::I64 => primitive::<Int64Type, 8>(raw, i64::from_be_bytes),
        Element::U64 => primitive::<UInt64Type, 8>(raw, u64::from_be_bytes),
        Element::F32 => primitive::<Float32Type, 4>(raw, f32::from_be_bytes),
        Element::F64 => primitive::<Float64Type, 8>(raw, f64::from_be_bytes),
    }
}

fn primitive<T: ArrowPrimitiveType, const N: usize>(
    raw: &[u8],
    from_be: fn([u8; N]) -> T::Native,
) -> ArrayRef {
    let values: Vec<T::Native> = raw
        .chunks_exact(N)
        .map(|c| {
            let mut bytes = [0u8; N];
            bytes.copy_from_slice(c);
            from_be(bytes)
        })
        .collect();
    Arc::new(PrimitiveArray::<T>::new(ScalarBuffer::from(values), None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_array_too_large_for_memory_is_an_error_not_an_overflow() {
        let basket = Basket {
            data: vec![0; 8],
            offsets: None,
        };
        let layout = Layout {
            element: Element::F32,
            shape: Shape::Fixed(usize::MAX / 2),
        };
        let mut g = Gathered {
            raw: Vec::new(),
            offsets: Some(vec![0]),
            inner: None,
        };
        let err = gather(&basket, layout, 1, 0..1, &mut g).unwrap_err();
        assert!(err.contains("8 bytes for 1 entries"), "{err}");
    }
}
