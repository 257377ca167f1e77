//! Column declarations: what a module reads and what it writes.

use arrow::datatypes::{DataType, Field, FieldRef};
use std::sync::Arc;

/// The type a module expects a consumed column to have.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnType {
    /// Exactly this type (list item names and nullability are not compared).
    Exact(DataType),
    /// Any integer or floating-point scalar (read as f64).
    Numeric,
    /// Any list of integers or floats (read per event as a list).
    NumericList,
    /// Any type.
    Any,
}

impl ColumnType {
    /// Whether a column of type `found` satisfies this expectation.
    pub fn accepts(&self, found: &DataType) -> bool {
        match self {
            ColumnType::Exact(dt) => same_shape(dt, found),
            ColumnType::Numeric => found.is_numeric(),
            ColumnType::NumericList => match found {
                DataType::List(f) | DataType::LargeList(f) => f.data_type().is_numeric(),
                _ => false,
            },
            ColumnType::Any => true,
        }
    }
}

impl std::fmt::Display for ColumnType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ColumnType::Exact(dt) => write!(f, "{}", type_name(dt)),
            ColumnType::Numeric => write!(f, "a numeric scalar"),
            ColumnType::NumericList => write!(f, "a list of numbers"),
            ColumnType::Any => write!(f, "any type"),
        }
    }
}

/// A column a module consumes.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSpec {
    /// Column name (a source column or a product `label.name`).
    pub name: String,
    /// The type the module reads it as.
    pub ty: ColumnType,
}

impl ColumnSpec {
    /// A column of exactly `data_type`.
    pub fn exact(name: impl Into<String>, data_type: DataType) -> Self {
        ColumnSpec {
            name: name.into(),
            ty: ColumnType::Exact(data_type),
        }
    }

    /// A numeric scalar column of any width.
    pub fn numeric(name: impl Into<String>) -> Self {
        ColumnSpec {
            name: name.into(),
            ty: ColumnType::Numeric,
        }
    }

    /// A list column of numbers of any width.
    pub fn numeric_list(name: impl Into<String>) -> Self {
        ColumnSpec {
            name: name.into(),
            ty: ColumnType::NumericList,
        }
    }

    /// A column of any type.
    pub fn any(name: impl Into<String>) -> Self {
        ColumnSpec {
            name: name.into(),
            ty: ColumnType::Any,
        }
    }
}

/// A column a producer adds; the framework names it `label.name`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductSpec {
    /// Product name without the module label.
    pub name: String,
    /// Its Arrow type.
    pub data_type: DataType,
}

impl ProductSpec {
    /// A product `name` of type `data_type`.
    pub fn new(name: impl Into<String>, data_type: DataType) -> Self {
        ProductSpec {
            name: name.into(),
            data_type,
        }
    }
}

/// `List<item>` with a nullable item field named "item", as the framework writes jagged columns.
pub fn list_of(item: DataType) -> DataType {
    DataType::List(item_field(item))
}

/// The item field of the framework's list columns.
pub fn item_field(item: DataType) -> FieldRef {
    Arc::new(Field::new("item", item, true))
}

/// Whether two types are the same up to list item names and nullability.
///
/// Parquet writers disagree on the name of a list's item field ("item", "element"), so two
/// `List<Float32>` columns from different tools must still match.
pub fn same_shape(a: &DataType, b: &DataType) -> bool {
    match (a, b) {
        (DataType::List(fa), DataType::List(fb))
        | (DataType::LargeList(fa), DataType::LargeList(fb)) => {
            same_shape(fa.data_type(), fb.data_type())
        }
        (DataType::FixedSizeList(fa, na), DataType::FixedSizeList(fb, nb)) => {
            na == nb && same_shape(fa.data_type(), fb.data_type())
        }
        (DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View, y) => {
            matches!(y, DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View)
        }
        _ => a == b,
    }
}

/// A short human name of a type: `List<Float32>`, `FixedSizeList<Float32, 138>`.
pub fn type_name(dt: &DataType) -> String {
    match dt {
        DataType::List(f) => format!("List<{}>", type_name(f.data_type())),
        DataType::LargeList(f) => format!("LargeList<{}>", type_name(f.data_type())),
        DataType::FixedSizeList(f, n) => {
            format!("FixedSizeList<{}, {n}>", type_name(f.data_type()))
        }
        other => format!("{other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_item_names_do_not_matter() {
        let a = list_of(DataType::Float32);
        let b = DataType::List(Arc::new(Field::new("element", DataType::Float32, false)));
        assert!(same_shape(&a, &b));
        assert!(!same_shape(&a, &list_of(DataType::Float64)));
        assert!(ColumnType::NumericList.accepts(&b));
        assert!(!ColumnType::Numeric.accepts(&b));
        assert!(ColumnType::Numeric.accepts(&DataType::Int64));
        assert_eq!(type_name(&a), "List<Float32>");
    }
}
