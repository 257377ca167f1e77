//! What a branch holds, from its C++ type name: an element type and how entries are laid out.
//!
//! | C++ type (as ROOT names it) | layout | Arrow column |
//! |---|---|---|
//! | `float`, `Int_t`, `int32_t`, `bool`, ... | one value per entry | the scalar type |
//! | `float[3]` | N values per entry | `List<T>` |
//! | `float[]` (a leaf counted by another branch, `x[n]`) | entry offsets in the basket | `List<T>` |
//! | `vector<float>`, `std::vector<int>` | entry offsets; a 10-byte header per entry | `List<T>` |

use arrow::datatypes::{DataType, Field};
use std::sync::Arc;

/// The type of one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Element {
    /// `bool` (one byte).
    Bool,
    /// 8-bit signed integer.
    I8,
    /// 8-bit unsigned integer.
    U8,
    /// 16-bit signed integer.
    I16,
    /// 16-bit unsigned integer.
    U16,
    /// 32-bit signed integer.
    I32,
    /// 32-bit unsigned integer.
    U32,
    /// 64-bit signed integer.
    I64,
    /// 64-bit unsigned integer.
    U64,
    /// 32-bit float.
    F32,
    /// 64-bit float.
    F64,
}

/// How a branch's entries are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// One value per entry.
    Scalar,
    /// A fixed number of values per entry (`float[3]`).
    Fixed(usize),
    /// A variable number of values per entry, found from the basket's entry offsets
    /// (`float[n]` counted by another branch).
    Counted,
    /// `std::vector<T>`: entry offsets, and each entry starts with a 10-byte header (byte
    /// count, class version, number of values).
    Vector,
}

/// A branch's element type and layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// The type of each value.
    pub element: Element,
    /// How entries are laid out.
    pub shape: Shape,
}

impl Element {
    /// Bytes per value.
    pub fn size(self) -> usize {
        match self {
            Element::Bool | Element::I8 | Element::U8 => 1,
            Element::I16 | Element::U16 => 2,
            Element::I32 | Element::U32 | Element::F32 => 4,
            Element::I64 | Element::U64 | Element::F64 => 8,
        }
    }

    /// The Arrow type of one value.
    pub fn data_type(self) -> DataType {
        match self {
            Element::Bool => DataType::Boolean,
            Element::I8 => DataType::Int8,
            Element::U8 => DataType::UInt8,
            Element::I16 => DataType::Int16,
            Element::U16 => DataType::UInt16,
            Element::I32 => DataType::Int32,
            Element::U32 => DataType::UInt32,
            Element::I64 => DataType::Int64,
            Element::U64 => DataType::UInt64,
            Element::F32 => DataType::Float32,
            Element::F64 => DataType::Float64,
        }
    }

    /// The element named by a C++ or ROOT type name, if it is a number type.
    pub fn from_cpp(name: &str) -> Option<Element> {
        Some(match name.trim() {
            "bool" | "Bool_t" => Element::Bool,
            "char" | "int8_t" | "Char_t" => Element::I8,
            "unsigned char" | "uint8_t" | "UChar_t" => Element::U8,
            "short" | "int16_t" | "Short_t" => Element::I16,
            "unsigned short" | "uint16_t" | "UShort_t" => Element::U16,
            "int" | "int32_t" | "Int_t" => Element::I32,
            "unsigned int" | "unsigned" | "uint32_t" | "UInt_t" => Element::U32,
            "long" | "long long" | "int64_t" | "Long64_t" | "Long_t" => Element::I64,
            "unsigned long" | "unsigned long long" | "uint64_t" | "ULong64_t" | "ULong_t" => {
                Element::U64
            }
            "float" | "Float_t" => Element::F32,
            "double" | "Double_t" => Element::F64,
            _ => return None,
        })
    }
}

impl Layout {
    /// The layout of a branch of C++ type `name`, or why it cannot be read.
    pub fn from_cpp(name: &str) -> Result<Layout, String> {
        let name = name.trim();
        let unsupported = || {
            format!(
                "type '{name}' is not supported (numbers, arrays of numbers and std::vector of numbers are)"
            )
        };
        let vector = name
            .strip_prefix("std::")
            .unwrap_or(name)
            .strip_prefix("vector<")
            .and_then(|rest| rest.strip_suffix('>'));
        if let Some(inner) = vector {
            let element = Element::from_cpp(inner).ok_or_else(unsupported)?;
            return Ok(Layout {
                element,
                shape: Shape::Vector,
            });
        }
        if let Some((inner, dims)) = name.split_once('[') {
            let element = Element::from_cpp(inner).ok_or_else(unsupported)?;
            let dim = dims.strip_suffix(']').ok_or_else(unsupported)?;
            let shape = match dim {
                "" => Shape::Counted,
                n => Shape::Fixed(n.parse().ok().filter(|&n| n > 0).ok_or_else(unsupported)?),
            };
            return Ok(Layout { element, shape });
        }
        let element = Element::from_cpp(name).ok_or_else(unsupported)?;
        Ok(Layout {
            element,
            shape: Shape::Scalar,
        })
    }

    /// The Arrow type of the column: the element type, or a list of it.
    pub fn data_type(&self) -> DataType {
        match self.shape {
            Shape::Scalar => self.element.data_type(),
            _ => DataType::List(Arc::new(Field::new(
                "item",
                self.element.data_type(),
                false,
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_type_names_of_root_and_uproot() {
        let l = |s: &str| Layout::from_cpp(s).unwrap();
        assert_eq!(l("float").shape, Shape::Scalar);
        assert_eq!(l("Long64_t").element, Element::I64);
        assert_eq!(
            l("int32_t[]"),
            Layout {
                element: Element::I32,
                shape: Shape::Counted
            }
        );
        assert_eq!(l("double[3]").shape, Shape::Fixed(3));
        assert_eq!(
            l("vector<float>"),
            Layout {
                element: Element::F32,
                shape: Shape::Vector
            }
        );
        assert_eq!(l("std::vector<int>").element, Element::I32);
        assert!(l("vector<bool>").data_type().is_nested());
        let e = Layout::from_cpp("vector<vector<float> >").unwrap_err();
        assert!(
            e.contains("'vector<vector<float> >' is not supported"),
            "{e}"
        );
        assert!(Layout::from_cpp("TString").is_err());
        assert!(Layout::from_cpp("float[0]").is_err());
    }
}
