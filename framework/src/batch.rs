//! The event batch: one Arrow record batch, one row per event, growing by product columns.

use crate::column::type_name;
use crate::error::ColumnError;
use crate::jagged::{Jagged, Nested};
use arrow::array::{
    Array, ArrayRef, ArrowPrimitiveType, BooleanArray, PrimitiveArray, RecordBatch,
};
use arrow::datatypes::{DataType, Field, FieldRef, Float64Type, Schema};
use std::sync::Arc;

/// A batch of events: named columns of equal length. Products are added as new columns.
///
/// Cloning is cheap: columns are reference counted.
#[derive(Debug, Clone, Default)]
pub struct EventBatch {
    fields: Vec<FieldRef>,
    columns: Vec<ArrayRef>,
    num_rows: usize,
}

impl EventBatch {
    /// A batch of `num_rows` events and no columns yet.
    pub fn with_rows(num_rows: usize) -> Self {
        EventBatch {
            num_rows,
            ..Default::default()
        }
    }

    /// Wraps a record batch (no copy).
    pub fn from_record_batch(batch: &RecordBatch) -> Self {
        EventBatch {
            fields: batch.schema().fields().iter().cloned().collect(),
            columns: batch.columns().to_vec(),
            num_rows: batch.num_rows(),
        }
    }

    /// The batch as a record batch with its columns in insertion order.
    pub fn to_record_batch(&self) -> Result<RecordBatch, arrow::error::ArrowError> {
        let schema = Arc::new(Schema::new(self.fields.clone()));
        let options = arrow::array::RecordBatchOptions::new().with_row_count(Some(self.num_rows));
        RecordBatch::try_new_with_options(schema, self.columns.clone(), &options)
    }

    /// Number of events.
    pub fn num_rows(&self) -> usize {
        self.num_rows
    }

    /// Column names in order.
    pub fn column_names(&self) -> impl Iterator<Item = &str> {
        self.fields.iter().map(|f| f.name().as_str())
    }

    /// The fields (name, type) in order.
    pub fn fields(&self) -> &[FieldRef] {
        &self.fields
    }

    fn position(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|f| f.name() == name)
    }

    /// Whether a column exists.
    pub fn has_column(&self, name: &str) -> bool {
        self.position(name).is_some()
    }

    /// The column `name`.
    pub fn column(&self, name: &str) -> Result<&ArrayRef, ColumnError> {
        self.position(name)
            .map(|i| &self.columns[i])
            .ok_or_else(|| ColumnError::Missing(name.to_string()))
    }

    /// Adds a column, or replaces one of the same name.
    pub fn insert(&mut self, name: &str, array: ArrayRef) -> Result<(), ColumnError> {
        if array.len() != self.num_rows {
            return Err(ColumnError::WrongLength {
                name: name.to_string(),
                expected: self.num_rows,
                found: array.len(),
            });
        }
        let field = Arc::new(Field::new(name, array.data_type().clone(), true));
        match self.position(name) {
            Some(i) => {
                self.fields[i] = field;
                self.columns[i] = array;
            }
            None => {
                self.fields.push(field);
                self.columns.push(array);
            }
        }
        Ok(())
    }

    /// The values of a primitive column; nulls are an error since they carry no value.
    pub fn primitive<P: ArrowPrimitiveType>(
        &self,
        name: &str,
    ) -> Result<&[P::Native], ColumnError> {
        let array = self.primitive_array::<P>(name)?;
        if array.null_count() > 0 {
            return Err(ColumnError::NullValues(name.to_string()));
        }
        Ok(array.values())
    }

    /// A primitive column as its Arrow array (nulls allowed).
    pub fn primitive_array<P: ArrowPrimitiveType>(
        &self,
        name: &str,
    ) -> Result<&PrimitiveArray<P>, ColumnError> {
        let column = self.column(name)?;
        column
            .as_any()
            .downcast_ref::<PrimitiveArray<P>>()
            .ok_or_else(|| wrong_type(name, &P::DATA_TYPE, column.data_type()))
    }

    /// A boolean column.
    pub fn boolean(&self, name: &str) -> Result<&BooleanArray, ColumnError> {
        let column = self.column(name)?;
        column
            .as_any()
            .downcast_ref::<BooleanArray>()
            .ok_or_else(|| wrong_type(name, &DataType::Boolean, column.data_type()))
    }

    /// A jagged `List<P>` column, read without copying.
    pub fn jagged<P: ArrowPrimitiveType>(
        &self,
        name: &str,
    ) -> Result<Jagged<'_, P::Native>, ColumnError> {
        Jagged::new::<P>(name, self.column(name)?.as_ref())
    }

    /// A nested `List<List<P>>` column (per event its objects, per object its values), read
    /// without copying.
    pub fn nested<P: ArrowPrimitiveType>(
        &self,
        name: &str,
    ) -> Result<Nested<'_, P::Native>, ColumnError> {
        Nested::new::<P>(name, self.column(name)?.as_ref())
    }

    /// Any numeric scalar column converted to f64 (nulls kept as nulls).
    pub fn numeric_as_f64(&self, name: &str) -> Result<PrimitiveArray<Float64Type>, ColumnError> {
        let column = self.column(name)?;
        if !column.data_type().is_numeric() {
            return Err(wrong_type(name, &DataType::Float64, column.data_type()));
        }
        let cast = arrow::compute::cast(column, &DataType::Float64)
            .map_err(|_| wrong_type(name, &DataType::Float64, column.data_type()))?;
        Ok(cast
            .as_any()
            .downcast_ref::<PrimitiveArray<Float64Type>>()
            .cloned()
            .unwrap_or_else(|| PrimitiveArray::new_null(self.num_rows)))
    }

    /// A batch holding only the named columns (no copy).
    pub fn select<'a>(
        &self,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Result<EventBatch, ColumnError> {
        let mut out = EventBatch::with_rows(self.num_rows);
        for name in names {
            let i = self
                .position(name)
                .ok_or_else(|| ColumnError::Missing(name.to_string()))?;
            out.fields.push(self.fields[i].clone());
            out.columns.push(self.columns[i].clone());
        }
        Ok(out)
    }

    /// The events where `mask` is true.
    pub fn filter(&self, mask: &BooleanArray) -> Result<EventBatch, arrow::error::ArrowError> {
        let columns = self
            .columns
            .iter()
            .map(|c| arrow::compute::filter(c, mask))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(EventBatch {
            fields: self.fields.clone(),
            columns,
            num_rows: mask.true_count(),
        })
    }
}

fn wrong_type(name: &str, expected: &DataType, found: &DataType) -> ColumnError {
    ColumnError::WrongType {
        name: name.to_string(),
        expected: type_name(expected),
        found: type_name(found),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{Float32Array, Int64Array};
    use arrow::datatypes::{Float32Type, Int64Type};

    #[test]
    fn insert_checks_length_and_reads_typed() {
        let mut b = EventBatch::with_rows(2);
        b.insert("x", Arc::new(Float32Array::from(vec![1.0, 2.0])))
            .unwrap();
        assert_eq!(b.primitive::<Float32Type>("x").unwrap(), &[1.0, 2.0]);
        let err = b
            .insert("y", Arc::new(Int64Array::from(vec![1])))
            .unwrap_err();
        assert_eq!(err.to_string(), "column 'y' has 1 rows, the batch has 2");
        assert!(matches!(
            b.primitive::<Int64Type>("x"),
            Err(ColumnError::WrongType { .. })
        ));
        assert_eq!(b.numeric_as_f64("x").unwrap().values(), &[1.0, 2.0]);
        assert!(matches!(b.column("z"), Err(ColumnError::Missing(_))));
    }

    #[test]
    fn filter_and_select() {
        let mut b = EventBatch::with_rows(3);
        b.insert("x", Arc::new(Float32Array::from(vec![1.0, 2.0, 3.0])))
            .unwrap();
        b.insert("y", Arc::new(Int64Array::from(vec![4, 5, 6])))
            .unwrap();
        let f = b
            .filter(&BooleanArray::from(vec![true, false, true]))
            .unwrap();
        assert_eq!(f.num_rows(), 2);
        assert_eq!(f.primitive::<Int64Type>("y").unwrap(), &[4, 6]);
        let s = b.select(["y"]).unwrap();
        assert_eq!(s.column_names().collect::<Vec<_>>(), vec!["y"]);
        assert_eq!(s.to_record_batch().unwrap().num_columns(), 1);
    }
}
