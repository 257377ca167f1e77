//! Per-event values the sinks and mass modules read: numeric columns (nulls kept, non-finite
//! values refused), weights and process labels.

use hh4b_framework::arrow::array::{Array, AsArray};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::column::type_name;
use hh4b_framework::{ColumnSpec, ColumnType, EventBatch, ModuleError};
use std::borrow::Cow;

/// The label of events whose process column is null.
pub const NULL_PROCESS: &str = "null";

/// The label of all events when no process column is given.
pub const ALL_PROCESSES: &str = "all";

/// A numeric column as f64, `None` for nulls; NaN or ±inf is an error naming the column and
/// the event row (no module silently propagates them).
pub fn finite_values(events: &EventBatch, name: &str) -> Result<Vec<Option<f64>>, ModuleError> {
    let values = events.numeric_as_f64(name)?;
    (0..values.len())
        .map(|i| {
            if values.is_null(i) {
                return Ok(None);
            }
            let v = values.value(i);
            if v.is_finite() {
                Ok(Some(v))
            } else {
                Err(ModuleError::event(
                    i,
                    format!("column '{name}' is not finite ({v})"),
                ))
            }
        })
        .collect()
}

/// Per-event weights from `column` (unit weights when `None`); a null weight is `None`.
pub fn weights(events: &EventBatch, column: Option<&str>) -> Result<Vec<Option<f64>>, ModuleError> {
    match column {
        Some(name) => finite_values(events, name),
        None => Ok(vec![Some(1.0); events.num_rows()]),
    }
}

/// What a process column may be: strings (the toy source's `process`) or integers
/// (`process_index`).
pub fn process_spec(name: &str) -> ColumnSpec {
    ColumnSpec {
        name: name.to_string(),
        ty: ColumnType::Any,
    }
}

/// Per-event process labels from `column` ([`ALL_PROCESSES`] for every event when `None`;
/// [`NULL_PROCESS`] for a null entry). Strings are borrowed, integers formatted.
pub fn process_labels<'a>(
    events: &'a EventBatch,
    column: Option<&str>,
) -> Result<Vec<Cow<'a, str>>, ModuleError> {
    let Some(name) = column else {
        return Ok(vec![Cow::Borrowed(ALL_PROCESSES); events.num_rows()]);
    };
    let array = events.column(name)?;
    let label = |valid: bool, value: Cow<'a, str>| {
        if valid {
            value
        } else {
            Cow::Borrowed(NULL_PROCESS)
        }
    };
    let labels = match array.data_type() {
        DataType::Utf8 => {
            let s = array.as_string::<i32>();
            (0..s.len())
                .map(|i| label(s.is_valid(i), Cow::Borrowed(s.value(i))))
                .collect()
        }
        DataType::LargeUtf8 => {
            let s = array.as_string::<i64>();
            (0..s.len())
                .map(|i| label(s.is_valid(i), Cow::Borrowed(s.value(i))))
                .collect()
        }
        DataType::Utf8View => {
            let s = array.as_string_view();
            (0..s.len())
                .map(|i| label(s.is_valid(i), Cow::Borrowed(s.value(i))))
                .collect()
        }
        dt if dt.is_integer() => {
            let ints = events.numeric_as_f64(name)?;
            (0..ints.len())
                .map(|i| label(ints.is_valid(i), Cow::Owned(format!("{}", ints.value(i)))))
                .collect()
        }
        dt => {
            return Err(ModuleError::batch(format!(
                "process column '{name}' is {}, expected strings or integers",
                type_name(dt)
            )));
        }
    };
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::BatchBuilder;

    #[test]
    fn values_weights_and_labels() {
        let events = BatchBuilder::new(2)
            .f64("x", &[1.5, f64::NAN])
            .i32("pi", &[3, 4])
            .utf8("p", &["qcd", "hh4b"])
            .build();
        let err = finite_values(&events, "x").unwrap_err();
        assert_eq!(err.row(), Some(1));
        assert!(err.to_string().contains("column 'x' is not finite"));
        assert_eq!(weights(&events, None).unwrap(), vec![Some(1.0); 2]);
        assert_eq!(process_labels(&events, Some("p")).unwrap(), ["qcd", "hh4b"]);
        assert_eq!(process_labels(&events, Some("pi")).unwrap(), ["3", "4"]);
        assert_eq!(process_labels(&events, None).unwrap(), ["all", "all"]);
        assert!(process_labels(&events, Some("x")).is_err());
    }
}
