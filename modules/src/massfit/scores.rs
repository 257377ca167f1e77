//! Reading a per-event column of classifier scores, as the mass fit, the correction and the
//! summed-probability sink need it: `FixedSizeList<Float32, 136|138>` or `List<Float32>`.

use hh4b_framework::arrow::array::{Array, FixedSizeListArray, Float32Array, ListArray};
use hh4b_framework::column::type_name;
use hh4b_framework::{EventBatch, ModuleError};

/// One slice of scores per event, `None` where the row is null. Borrowed: no copy.
///
/// The length is not checked here: a wrong length is the fit's business (it reports a status).
pub fn score_rows<'a>(
    events: &'a EventBatch,
    name: &str,
) -> Result<Vec<Option<&'a [f32]>>, ModuleError> {
    let column = events.column(name)?;
    let wrong = || {
        ModuleError::batch(format!(
            "column '{name}' is {}, expected FixedSizeList<Float32, 136|138> or List<Float32>",
            type_name(column.data_type())
        ))
    };
    let any = column.as_any();
    let (values, ranges): (&dyn Array, Vec<Option<(usize, usize)>>) =
        if let Some(list) = any.downcast_ref::<FixedSizeListArray>() {
            let n = list.value_length() as usize;
            let rows = (0..list.len())
                .map(|i| list.is_valid(i).then(|| (list.value_offset_at(i), n)))
                .collect();
            (list.values().as_ref(), rows)
        } else if let Some(list) = any.downcast_ref::<ListArray>() {
            let offsets = list.value_offsets();
            let rows = (0..list.len())
                .map(|i| {
                    let start = offsets[i] as usize;
                    list.is_valid(i)
                        .then(|| (start, offsets[i + 1] as usize - start))
                })
                .collect();
            (list.values().as_ref(), rows)
        } else {
            return Err(wrong());
        };
    let floats = values
        .as_any()
        .downcast_ref::<Float32Array>()
        .ok_or_else(wrong)?;
    ranges
        .into_iter()
        .enumerate()
        .map(|(row, range)| {
            let Some((start, len)) = range else {
                return Ok(None);
            };
            // The child slots of null rows may be null; only a valid row's own scores count.
            if floats.null_count() > 0 && (start..start + len).any(|k| floats.is_null(k)) {
                return Err(ModuleError::event(
                    row,
                    format!("column '{name}' holds a null score"),
                ));
            }
            Ok(Some(&floats.values()[start..start + len]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::ArrayRef;
    use hh4b_framework::arrow::datatypes::{DataType, Field};
    use hh4b_framework::harness::BatchBuilder;
    use std::sync::Arc;

    #[test]
    fn reads_fixed_size_and_jagged_lists_with_nulls() {
        let field = Arc::new(Field::new("item", DataType::Float32, true));
        let values = Arc::new(Float32Array::from(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        let nulls = Some(vec![true, false, true].into());
        let fixed: ArrayRef = Arc::new(FixedSizeListArray::new(field, 2, values, nulls));
        let events = BatchBuilder::new(3)
            .column("fixed", fixed)
            .list_f32("jagged", &[&[1.0], &[2.0, 3.0], &[]])
            .f32("flat", &[1.0, 2.0, 3.0])
            .build();
        let rows = score_rows(&events, "fixed").unwrap();
        assert_eq!(
            rows,
            vec![Some(&[1.0, 2.0][..]), None, Some(&[5.0, 6.0][..])]
        );
        let rows = score_rows(&events, "jagged").unwrap();
        assert_eq!(
            rows,
            vec![Some(&[1.0][..]), Some(&[2.0, 3.0][..]), Some(&[][..])]
        );
        let err = score_rows(&events, "flat").unwrap_err().to_string();
        assert!(err.contains("column 'flat' is Float32"), "{err}");
    }

    #[test]
    fn a_null_score_inside_a_valid_row_is_an_event_error() {
        let field = Arc::new(Field::new("item", DataType::Float32, true));
        let values = Arc::new(Float32Array::from(vec![Some(1.0), None]));
        let fixed: ArrayRef = Arc::new(FixedSizeListArray::new(field, 1, values, None));
        let events = BatchBuilder::new(2).column("s", fixed).build();
        assert_eq!(score_rows(&events, "s").unwrap_err().row(), Some(1));
    }
}
