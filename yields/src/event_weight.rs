//! A sample's per-event weight column as the `events` view multiplies it in.
//!
//! A number column is taken as it is. A list column is a ROOT ntuple's vector of generator
//! weights (the paper's ntupler writes `vector<float> gen_weight`, the nominal weight first
//! and its variations after it): its first element is the event's weight. An event whose list
//! is empty or null has no weight, and a sum over it would silently drop the event, so the
//! query that reads it fails, naming the sample and the column.

use datafusion::arrow::array::{Array, ArrayRef, Float64Array, GenericListArray, OffsetSizeTrait};
use datafusion::arrow::compute::cast;
use datafusion::arrow::datatypes::DataType;
use datafusion::common::{DataFusionError, Result};
use datafusion::logical_expr::{ColumnarValue, Volatility, create_udf};
use datafusion::prelude::{Expr, ident};
use std::sync::Arc;

/// The weight of each event of `sample` from its column `column` of type `data_type`: the
/// column itself for a number, its first element for a list of numbers; `Err` (a message for
/// the sample's error) for any other type.
pub fn event_weight(sample: &str, column: &str, data_type: &DataType) -> Result<Expr, String> {
    match data_type {
        t if t.is_numeric() => Ok(ident(column)),
        DataType::List(item) | DataType::LargeList(item) if item.data_type().is_numeric() => {
            let (sample, name) = (sample.to_string(), column.to_string());
            let first = create_udf(
                "first_weight",
                vec![data_type.clone()],
                DataType::Float64,
                Volatility::Immutable,
                Arc::new(move |args: &[ColumnarValue]| {
                    let lists = ColumnarValue::values_to_arrays(args)?;
                    first_elements(&lists[0]).map_err(|_| {
                        DataFusionError::Execution(format!(
                            "sample '{sample}': an event's event_weight '{name}' is an empty \
                             list (its first element is the event's weight)"
                        ))
                    })
                }),
            );
            Ok(first.call(vec![ident(column)]))
        }
        other => Err(format!(
            "event_weight column '{column}' is of type {other}; it must be a number or a list of \
             numbers (generator weights, the first the event's)"
        )),
    }
}

/// The first element of every row of a list array as Float64, or the first row whose list is
/// empty, null or starts with a null.
fn first_elements(lists: &ArrayRef) -> Result<ColumnarValue, usize> {
    match lists.data_type() {
        DataType::LargeList(_) => first_of(lists.as_any().downcast_ref::<GenericListArray<i64>>()),
        _ => first_of(lists.as_any().downcast_ref::<GenericListArray<i32>>()),
    }
}

fn first_of<O: OffsetSizeTrait>(
    lists: Option<&GenericListArray<O>>,
) -> Result<ColumnarValue, usize> {
    let lists = lists.expect("first_weight is declared for list arrays only");
    let values = cast(lists.values(), &DataType::Float64).expect("numbers cast to Float64");
    let values = values
        .as_any()
        .downcast_ref::<Float64Array>()
        .expect("a Float64 cast is a Float64Array");
    let offsets = lists.value_offsets();
    let weights = (0..lists.len())
        .map(|row| {
            let start = offsets[row].as_usize();
            let usable = lists.is_valid(row) && offsets[row + 1].as_usize() > start;
            match usable && values.is_valid(start) {
                true => Ok(values.value(start)),
                false => Err(row),
            }
        })
        .collect::<Result<Vec<f64>, usize>>()?;
    Ok(ColumnarValue::Array(Arc::new(Float64Array::from(weights))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use datafusion::arrow::array::ListArray;
    use datafusion::arrow::datatypes::{Field, Float32Type};

    fn lists(rows: Vec<Option<Vec<Option<f32>>>>) -> ArrayRef {
        Arc::new(ListArray::from_iter_primitive::<Float32Type, _, _>(rows))
    }

    fn floats(v: ColumnarValue) -> Vec<f64> {
        let ColumnarValue::Array(a) = v else {
            panic!("an array")
        };
        a.as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .values()
            .to_vec()
    }

    #[test]
    fn a_list_gives_its_first_element() {
        let l = lists(vec![
            Some(vec![Some(2.0), Some(5.0)]),
            Some(vec![Some(0.5)]),
        ]);
        assert_eq!(floats(first_elements(&l).unwrap()), vec![2.0, 0.5]);
    }

    #[test]
    fn an_empty_or_null_list_names_its_row() {
        let l = lists(vec![Some(vec![Some(1.0)]), Some(vec![]), None]);
        assert_eq!(first_elements(&l).unwrap_err(), 1);
        let l = lists(vec![Some(vec![Some(1.0)]), None]);
        assert_eq!(first_elements(&l).unwrap_err(), 1);
        let l = lists(vec![Some(vec![None, Some(1.0)])]);
        assert_eq!(first_elements(&l).unwrap_err(), 0);
    }

    #[test]
    fn other_types_are_refused_by_name() {
        let strings = DataType::List(Arc::new(Field::new("item", DataType::Utf8, true)));
        let e = event_weight("qcd", "gen_weight", &strings).unwrap_err();
        assert!(
            e.contains("'gen_weight' is of type List") && e.contains("number"),
            "{e}"
        );
        assert!(event_weight("qcd", "w", &DataType::Float32).is_ok());
    }
}
