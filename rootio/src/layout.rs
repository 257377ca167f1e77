//! What a branch holds, from its C++ type name: an element type and how entries are laid out.
//!
//! | C++ type (as ROOT names it) | layout | Arrow column |
//! |---|---|---|
//! | `float`, `Int_t`, `int32_t`, `bool`, ... | one value per entry | the scalar type |
//! | `float[3]` | N values per entry | `List<T>` |
//! | `float[]` (a leaf counted by another branch, `x[n]`) | entry offsets in the basket | `List<T>` |
//! | `vector<float>`, `std::vector<int>` | entry offsets; a 10-byte header per entry | `List<T>` |
//! | a number member of a split `TClonesArray` or STL collection (`Coll.PT`) | entry offsets | `List<T>` |
//! | a `TRefArray` member of one (`Jet.Constituents`), shown as `TRefArray[]` | entry offsets; one array per object | `List<List<UInt32>>`: each object's unique ids |
//! | a `TLorentzVector` member of one, or an array of them (`Jet.SoftDroppedP4[5]`) | entry offsets; the vectors serialized one after another | `List<List<Float64>>`: per object, x, y, z, t of each vector |
//!
//! [`describe`] finds a branch's type and layout from its metadata; anything else (objects,
//! arrays of numbers inside a collection's objects, leaf lists) gets the reason it is not
//! read, naming its type.

use crate::meta::{BranchMeta, MemberTypes};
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
    /// A `TRefArray` member of a split collection: entry offsets, and each entry holds one
    /// serialized `TRefArray` per object (`ref_array`); the values are the unique ids.
    RefArrays,
    /// A `TLorentzVector` member of a split collection (1 per object) or a fixed array of them
    /// (`[5]`: 5): entry offsets, and each entry holds the vectors serialized one after another
    /// (`lorentz`); the values are each object's x, y, z, t, vector after vector.
    LorentzVectors(usize),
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

    /// Its C++ name, as a branch's type shows it.
    pub fn cpp_name(self) -> &'static str {
        match self {
            Element::Bool => "bool",
            Element::I8 => "int8_t",
            Element::U8 => "uint8_t",
            Element::I16 => "int16_t",
            Element::U16 => "uint16_t",
            Element::I32 => "int32_t",
            Element::U32 => "uint32_t",
            Element::I64 => "int64_t",
            Element::U64 => "uint64_t",
            Element::F32 => "float",
            Element::F64 => "double",
        }
    }

    /// The element of a leaf class (`TLeafF`), if it holds numbers.
    fn of_leaf(class: &str, unsigned: bool) -> Option<Element> {
        let signed = match class {
            "TLeafO" => return Some(Element::Bool),
            "TLeafF" => return Some(Element::F32),
            "TLeafD" => return Some(Element::F64),
            "TLeafB" => Element::I8,
            "TLeafS" => Element::I16,
            "TLeafI" => Element::I32,
            "TLeafL" | "TLeafG" => Element::I64,
            _ => return None,
        };
        Some(match unsigned {
            false => signed,
            true => signed.unsigned(),
        })
    }

    fn unsigned(self) -> Element {
        match self {
            Element::I8 => Element::U8,
            Element::I16 => Element::U16,
            Element::I32 => Element::U32,
            Element::I64 => Element::U64,
            other => other,
        }
    }

    /// The element of a streamer type code (`TStreamerInfo::EReadWrite`), if it is a number
    /// stored as itself (`Double32_t` and `Float16_t`, stored packed, are not).
    fn of_streamer_type(code: i32) -> Option<Element> {
        Some(match code {
            1 => Element::I8,
            2 => Element::I16,
            3 | 6 => Element::I32,
            4 | 16 => Element::I64,
            5 => Element::F32,
            8 => Element::F64,
            11 => Element::U8,
            12 => Element::U16,
            13 => Element::U32,
            14 | 17 => Element::U64,
            18 => Element::Bool,
            _ => return None,
        })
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

    /// The Arrow type of the column: the element type, a list of it, or (a `TRefArray` per
    /// object) a list of lists of it.
    pub fn data_type(&self) -> DataType {
        let list = |t: DataType| DataType::List(Arc::new(Field::new("item", t, false)));
        match self.shape {
            Shape::Scalar => self.element.data_type(),
            Shape::RefArrays | Shape::LorentzVectors(_) => list(list(self.element.data_type())),
            _ => list(self.element.data_type()),
        }
    }
}

/// ROOT's `fType` of a `TBranchElement` holding a `TClonesArray` or an STL collection (the
/// branch counts the objects) and of a member branch of either.
const CLONES: i32 = 3;
const STL: i32 = 4;
const CLONES_MEMBER: i32 = 31;
const STL_MEMBER: i32 = 41;
/// Added to a streamer type code for a fixed-size array of it (`Float_t FracPt[5]`).
const ARRAY_OFFSET: i32 = 20;
/// The streamer type of `TObject::fBits` (`kBits`): a `UInt_t`, followed by a 2-byte process id
/// in objects that a `TRef` points to, so its values are not of one size.
const BITS: i32 = 15;
/// The streamer type of an object member streamed by its class (`kObject`), such as a
/// `TRefArray`.
const OBJECT: i32 = 61;

/// A branch's C++ type (as `hh4b inspect` shows it) and how to read it, or why it cannot be.
pub(crate) fn describe(b: &BranchMeta, members: &MemberTypes) -> (String, Result<Layout, String>) {
    let Some(e) = &b.element else {
        return describe_leaf(b);
    };
    match e.kind {
        CLONES | STL => (
            format!("{} (object count)", collection_name(e.kind, &e.class_name)),
            Ok(Layout {
                element: Element::I32,
                shape: Shape::Scalar,
            }),
        ),
        CLONES_MEMBER | STL_MEMBER => describe_member(b, &e.class_name, e.streamer_type, members),
        0 if b.branches.is_empty() && e.streamer_type == -1 => {
            (e.class_name.clone(), Layout::from_cpp(&e.class_name))
        }
        0 if b.branches.is_empty() => match Element::of_streamer_type(e.streamer_type) {
            Some(element) => (
                element.cpp_name().to_string(),
                Ok(Layout {
                    element,
                    shape: Shape::Scalar,
                }),
            ),
            None => {
                let t = member_type(b, &e.class_name, e.streamer_type, members);
                let why = format!("a member of type '{t}' is not supported");
                (t, Err(why))
            }
        },
        _ => (
            e.class_name.clone(),
            Err(format!(
                "an object of class '{}' split into sub-branches: read its members' branches instead",
                e.class_name
            )),
        ),
    }
}

fn collection_name(kind: i32, class: &str) -> String {
    match kind {
        CLONES => "TClonesArray".to_string(),
        _ => class.to_string(),
    }
}

/// A plain branch: its leaf's class and title (`x`, `x[n]`, `x[3]`).
fn describe_leaf(b: &BranchMeta) -> (String, Result<Layout, String>) {
    let [leaf] = b.leaves.as_slice() else {
        let why = format!(
            "a leaf list of {} leaves is not supported (one leaf per branch is)",
            b.leaves.len()
        );
        return ("leaf list".to_string(), Err(why));
    };
    let Some(element) = Element::of_leaf(&leaf.class, leaf.unsigned) else {
        let why = format!("leaves of class {} are not supported", leaf.class);
        return (leaf.class.clone(), Err(why));
    };
    let dims: Vec<&str> = leaf
        .title
        .split('[')
        .skip(1)
        .map(|d| d.trim_end_matches(']'))
        .collect();
    let name = element.cpp_name();
    match dims.as_slice() {
        [] => (
            name.to_string(),
            Ok(Layout {
                element,
                shape: Shape::Scalar,
            }),
        ),
        [d] => match d.parse::<usize>() {
            Ok(n) => (
                format!("{name}[{n}]"),
                Layout::from_cpp(&format!("{name}[{n}]")),
            ),
            Err(_) => (
                format!("{name}[]"),
                Ok(Layout {
                    element,
                    shape: Shape::Counted,
                }),
            ),
        },
        _ => {
            let t = format!("{name}[{}]", dims.join("]["));
            let why = format!("type '{t}' (a multi-dimensional array) is not supported");
            (t, Err(why))
        }
    }
}

/// A member of a split collection's objects: one value per object.
fn describe_member(
    b: &BranchMeta,
    class: &str,
    code: i32,
    members: &MemberTypes,
) -> (String, Result<Layout, String>) {
    if let Some(element) = Element::of_streamer_type(code) {
        let layout = Layout {
            element,
            shape: Shape::Counted,
        };
        return (format!("{}[]", element.cpp_name()), Ok(layout));
    }
    let t = member_type(b, class, code, members);
    if let Some(layout) = lorentz_vectors(code, &t) {
        return (t, Ok(layout));
    }
    if code == OBJECT && t == "TRefArray" {
        let layout = Layout {
            element: Element::U32,
            shape: Shape::RefArrays,
        };
        return ("TRefArray[]".to_string(), Ok(layout));
    }
    if code == BITS {
        let why =
            "TObject's bits: referenced objects add a process id to theirs, so they are not read"
                .to_string();
        return (t, Err(why));
    }
    let why = match Element::of_streamer_type(code - ARRAY_OFFSET) {
        Some(_) => format!(
            "member type '{t}' is a fixed array in each object (a 2-D array per entry), which is not supported"
        ),
        None => format!("member type '{t}' is not supported (members that are numbers are)"),
    };
    (t, Err(why))
}

/// The layout of a `TLorentzVector` member (`kObject`) or of a fixed array of them (`kObject`
/// + 20, type `TLorentzVector[N]`).
fn lorentz_vectors(code: i32, t: &str) -> Option<Layout> {
    let count = match t.strip_prefix("TLorentzVector")? {
        "" if code == OBJECT => 1,
        dims if code == OBJECT + ARRAY_OFFSET => dims
            .strip_prefix('[')?
            .strip_suffix(']')?
            .parse()
            .ok()
            .filter(|&n| n > 0)?,
        _ => return None,
    };
    Some(Layout {
        element: Element::F64,
        shape: Shape::LorentzVectors(count),
    })
}

/// The C++ type of the member a branch holds, from the streamer info (`TRefArray`,
/// `Float_t[5]`), or its type code where the file does not say.
fn member_type(b: &BranchMeta, class: &str, code: i32, members: &MemberTypes) -> String {
    let member = b.name.rsplit('.').next().unwrap_or(&b.name);
    let member = member.split('[').next().unwrap_or(member);
    match members.get(&(class.to_string(), member.to_string())) {
        Some(m) if m.array_dims > 0 => {
            let dims = b.name.find('[').map_or("[]", |i| &b.name[i..]);
            format!("{}{dims}", m.type_name)
        }
        Some(m) => m.type_name.clone(),
        None => format!("streamer type {code}"),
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
