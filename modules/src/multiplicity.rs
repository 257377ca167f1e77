//! `Multiplicity`: the number of entries per event of a list column (particles, jets, ...).

use hh4b_framework::arrow::array::{Array, ArrayRef, Int32Array, ListArray};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, ColumnType, Configurable, EventBatch, ModuleError, Producer,
    ProductSpec,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`Multiplicity`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MultiplicityParams {
    /// A list column, e.g. `part_px` for the number of particles.
    pub column: String,
}

/// Produces `n` (Int32): the length of each event's list (0 for a null entry).
#[derive(Debug)]
pub struct Multiplicity {
    column: String,
}

impl Configurable for Multiplicity {
    const TYPE: &'static str = "Multiplicity";
    const SUMMARY: &'static str = "Counts the entries of a list column per event (product: n)";
    type Params = MultiplicityParams;

    fn build(p: MultiplicityParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        Ok(Multiplicity { column: p.column })
    }
}

impl Producer for Multiplicity {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let any_list = ColumnSpec {
            name: self.column.clone(),
            ty: ColumnType::Any,
        };
        vec![any_list]
    }

    fn produces(&self) -> Vec<ProductSpec> {
        vec![ProductSpec::new("n", DataType::Int32)]
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let column = events.column(&self.column)?;
        let list = column.as_any().downcast_ref::<ListArray>().ok_or_else(|| {
            ModuleError::batch(format!(
                "column '{}' is {}, not a list",
                self.column,
                column.data_type()
            ))
        })?;
        let counts: Int32Array = (0..list.len())
            .map(|i| {
                if list.is_null(i) {
                    0
                } else {
                    list.value_length(i)
                }
            })
            .collect::<Vec<i32>>()
            .into();
        Ok(vec![Arc::new(counts)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::datatypes::Int32Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    #[test]
    fn counts_entries_per_event() {
        let m: Multiplicity = configure("column = 'part_px'").unwrap();
        let events = BatchBuilder::new(3)
            .list_f32("part_px", &[&[1.0, 2.0], &[], &[3.0]])
            .build();
        let out = produce(&m, "npart", &events).unwrap();
        assert_eq!(out.primitive::<Int32Type>("npart.n").unwrap(), &[2, 0, 1]);
    }

    #[test]
    fn a_scalar_column_is_an_error() {
        let m: Multiplicity = configure("column = 'x'").unwrap();
        let events = BatchBuilder::new(1).f32("x", &[1.0]).build();
        assert!(
            produce(&m, "n", &events)
                .unwrap_err()
                .to_string()
                .contains("not a list")
        );
    }
}
