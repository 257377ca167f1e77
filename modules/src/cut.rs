//! `Cut`: keeps events whose value of a numeric column lies in a range.

use hh4b_framework::arrow::array::{Array, BooleanArray};
use hh4b_framework::{BuildContext, ColumnSpec, Configurable, EventBatch, Filter, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Parameters of [`Cut`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CutParams {
    /// Numeric column or product to cut on (any integer or float type).
    pub column: String,
    /// Keep events with value >= min.
    #[serde(default)]
    pub min: Option<f64>,
    /// Keep events with value <= max.
    #[serde(default)]
    pub max: Option<f64>,
}

/// Keeps events with `min <= column <= max`; a null value fails, a NaN is an error.
#[derive(Debug)]
pub struct Cut {
    column: String,
    min: f64,
    max: f64,
}

impl Configurable for Cut {
    const TYPE: &'static str = "Cut";
    const SUMMARY: &'static str = "Keeps events whose numeric column lies in [min, max]";
    type Params = CutParams;

    fn build(p: CutParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.min.is_none() && p.max.is_none() {
            return Err(ModuleError::config("give min, max or both"));
        }
        let (min, max) = (
            p.min.unwrap_or(f64::NEG_INFINITY),
            p.max.unwrap_or(f64::INFINITY),
        );
        if min.is_nan() || max.is_nan() || min > max {
            return Err(ModuleError::config(format!("empty range [{min}, {max}]")));
        }
        Ok(Cut {
            column: p.column,
            min,
            max,
        })
    }
}

impl Filter for Cut {
    fn consumes(&self) -> Vec<ColumnSpec> {
        vec![ColumnSpec::numeric(&self.column)]
    }

    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError> {
        let values = events.numeric_as_f64(&self.column)?;
        let mut keep = Vec::with_capacity(values.len());
        for i in 0..values.len() {
            if values.is_null(i) {
                keep.push(false);
                continue;
            }
            let v = values.value(i);
            if v.is_nan() {
                return Err(ModuleError::event(
                    i,
                    format!("column '{}' is NaN", self.column),
                ));
            }
            keep.push(v >= self.min && v <= self.max);
        }
        Ok(BooleanArray::from(keep))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, configure, filter};

    #[test]
    fn edges_are_inclusive_and_nulls_fail() {
        let cut: Cut = configure("column = 'ht'\nmin = 330.0").unwrap();
        let events = BatchBuilder::new(3)
            .f32("ht", &[329.9, 330.0, 500.0])
            .build();
        assert_eq!(filter(&cut, &events).unwrap(), [false, true, true]);
        let cut: Cut = configure("column = 'n'\nmax = 2").unwrap();
        let events = BatchBuilder::new(3).i32("n", &[1, 2, 3]).build();
        assert_eq!(filter(&cut, &events).unwrap(), [true, true, false]);
    }

    #[test]
    fn nan_is_an_error_naming_the_event_row() {
        let cut: Cut = configure("column = 'x'\nmin = 0.0").unwrap();
        let events = BatchBuilder::new(2).f64("x", &[1.0, f64::NAN]).build();
        let err = filter(&cut, &events).unwrap_err();
        assert_eq!(err.row(), Some(1));
        assert_eq!(err.to_string(), "column 'x' is NaN");
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(configure::<Cut>("column = 'x'").unwrap_err()[0].contains("give min, max"));
        assert!(
            configure::<Cut>("column = 'x'\nmin = 2.0\nmax = 1.0").unwrap_err()[0]
                .contains("empty range")
        );
        assert_eq!(
            configure::<Cut>("colum = 'x'").unwrap_err(),
            ["unknown parameter 'colum' (did you mean 'column'?)"]
        );
    }
}
