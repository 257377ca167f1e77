//! A tree's metadata as ROOT writes it: the `TTree` object with its branches (`TBranch`,
//! `TBranchElement` and their sub-branches) and leaves, and the file's streamer info (the
//! members of each class, for naming the type of a member branch).
//!
//! Layouts follow ROOT's streamers for `TTree` versions 18–20, `TBranch` 10–13,
//! `TBranchElement` 8–10 and `TLeaf` 2, as uproot reads them; every other part of these
//! objects is skipped by its byte count.

use crate::streamed::{Failure, ObjectReader};
use std::collections::HashMap;

/// One branch, with its sub-branches.
#[derive(Debug, Clone)]
pub(crate) struct BranchMeta {
    /// Full name (a member of a split collection: `Collection.Member`).
    pub name: String,
    /// Number of entries it holds.
    pub entries: i64,
    /// Its leaves (one, but for a leaf list).
    pub leaves: Vec<LeafMeta>,
    /// Its sub-branches (a split object or collection).
    pub branches: Vec<BranchMeta>,
    /// What a `TBranchElement` holds; `None` for a plain `TBranch`.
    pub element: Option<ElementMeta>,
}

/// What a `TBranchElement` stores.
#[derive(Debug, Clone)]
pub(crate) struct ElementMeta {
    /// The class it holds (a collection's member branch: the collection's element class).
    pub class_name: String,
    /// ROOT's `fType`: 0 an object or member, 3 a `TClonesArray`, 4 an STL collection,
    /// 31 / 41 a member of either.
    pub kind: i32,
    /// The member's type code (`TStreamerInfo::EReadWrite`: 5 float, 3 int, ...); −1 for a
    /// whole object.
    pub streamer_type: i32,
}

/// One leaf.
#[derive(Debug, Clone)]
pub(crate) struct LeafMeta {
    /// Its class (`TLeafF`, `TLeafI`, `TLeafElement`, ...).
    pub class: String,
    /// Its title: the name with its dimensions (`x[n]`, `x[3]`).
    pub title: String,
    /// Whether the integer type is unsigned.
    pub unsigned: bool,
}

/// The tree: entries and top-level branches.
#[derive(Debug)]
pub(crate) struct TreeMeta {
    /// Number of entries.
    pub entries: i64,
    /// Top-level branches in order.
    pub branches: Vec<BranchMeta>,
}

/// A member of a class, from the streamer info.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MemberType {
    /// Its C++ type (`Float_t`, `TRefArray`, `TLorentzVector`).
    pub type_name: String,
    /// Its array dimensions (`[5]`: one), 0 for none.
    pub array_dims: i32,
}

/// Members by (class, member name).
pub(crate) type MemberTypes = HashMap<(String, String), MemberType>;

/// What one object pointer held, of the classes read here.
enum Object {
    Branch(BranchMeta),
    Leaf(LeafMeta),
    Array(Vec<Object>),
    Class(String, Vec<(String, MemberType)>),
    Member(String, MemberType),
    Other,
}

/// The `TTree` object (its uncompressed payload after a key of `key_len` bytes).
pub(crate) fn read_tree(payload: &[u8], key_len: usize) -> Result<TreeMeta, Failure> {
    let mut r = ObjectReader::new(payload, key_len);
    let part = r.part("TTree")?;
    if !(18..=20).contains(&part.version) {
        return Err(format!(
            "TTree version {} is not supported (18 to 20: ROOT 5.30 and later)",
            part.version
        ));
    }
    r.named()?;
    for base in ["TAttLine", "TAttFill", "TAttMarker"] {
        r.skip_part(base)?;
    }
    let bad = |_| "the TTree's counters are cut short".to_string();
    let c = r.cursor();
    let entries = c.i64().map_err(bad)?;
    // fTotBytes .. fFlushedBytes (4 × i64), fWeight (f64), fTimerInterval .. fDefaultEntryOffsetLen (4 × i32)
    c.skip(4 * 8 + 8 + 4 * 4).map_err(bad)?;
    let clusters = match part.version {
        18 => 0,
        _ => c.i32().map_err(bad)?,
    };
    // fMaxEntries .. fEstimate (6 × i64)
    c.skip(6 * 8).map_err(bad)?;
    if part.version >= 19 {
        let n = usize::try_from(clusters).map_err(|_| "negative cluster count".to_string())?;
        for _ in 0..2 {
            // fClusterRangeEnd, fClusterSize: a marker byte, then n × i64
            c.skip(1 + 8 * n).map_err(bad)?;
        }
    }
    if part.version >= 20 {
        r.skip_part("ROOT::TIOFeatures")?;
    }
    let branches = branch_array(&mut r)?;
    r.end(&part, "TTree")?;
    Ok(TreeMeta { entries, branches })
}

/// The members of every class in the file's streamer info (the payload of its `StreamerInfo`
/// key).
pub(crate) fn read_member_types(payload: &[u8], key_len: usize) -> Result<MemberTypes, Failure> {
    let mut r = ObjectReader::new(payload, key_len);
    let mut out = MemberTypes::new();
    for object in list(&mut r)? {
        if let Object::Class(class, members) = object {
            for (name, member) in members {
                out.insert((class.clone(), name), member);
            }
        }
    }
    Ok(out)
}

/// Reads the object behind a pointer, for the classes read here.
fn any(r: &mut ObjectReader, class: &str) -> Result<Object, Failure> {
    Ok(match class {
        "TBranch" => Object::Branch(branch(r)?),
        "TBranchElement" => Object::Branch(branch_element(r)?),
        "TObjArray" => Object::Array(obj_array(r)?),
        "TList" => Object::Array(list(r)?),
        "TStreamerInfo" => streamer_info(r)?,
        c if c.starts_with("TStreamer") => {
            let (name, member) = streamer_element(r)?;
            Object::Member(name, member)
        }
        c if c.starts_with("TLeaf") => Object::Leaf(leaf(r, c)?),
        _ => Object::Other,
    })
}

fn pointer(r: &mut ObjectReader) -> Result<Option<Object>, Failure> {
    r.pointer(&mut any)
}

fn obj_array(r: &mut ObjectReader) -> Result<Vec<Object>, Failure> {
    let part = r.part("TObjArray")?;
    r.object_base()?;
    r.string("TObjArray's name")?;
    let bad = |_| "TObjArray is cut short".to_string();
    let n = r.cursor().i32().map_err(bad)?;
    r.cursor().i32().map_err(bad)?; // lower bound
    let mut out = Vec::new();
    for _ in 0..n.max(0) {
        if let Some(o) = pointer(r)? {
            out.push(o);
        }
    }
    r.end(&part, "TObjArray")?;
    Ok(out)
}

fn list(r: &mut ObjectReader) -> Result<Vec<Object>, Failure> {
    let part = r.part("TList")?;
    r.object_base()?;
    r.string("TList's name")?;
    let n = r
        .cursor()
        .i32()
        .map_err(|_| "TList is cut short".to_string())?;
    let mut out = Vec::new();
    for _ in 0..n.max(0) {
        if let Some(o) = pointer(r)? {
            out.push(o);
        }
        r.string("a TList option")?;
    }
    r.end(&part, "TList")?;
    Ok(out)
}

fn branch_array(r: &mut ObjectReader) -> Result<Vec<BranchMeta>, Failure> {
    Ok(obj_array(r)?
        .into_iter()
        .filter_map(|o| match o {
            Object::Branch(b) => Some(b),
            _ => None,
        })
        .collect())
}

fn branch(r: &mut ObjectReader) -> Result<BranchMeta, Failure> {
    let part = r.part("TBranch")?;
    if !(10..=13).contains(&part.version) {
        return Err(format!(
            "TBranch version {} is not supported (10 to 13)",
            part.version
        ));
    }
    let (name, _) = r.named()?;
    r.skip_part("TAttFill")?;
    let bad = |_| format!("branch '{name}' is cut short");
    // fCompress, fBasketSize, fEntryOffsetLen, fWriteBasket (4 × i32), fEntryNumber (i64)
    r.cursor().skip(4 * 4 + 8).map_err(bad)?;
    if part.version >= 13 {
        r.skip_part("ROOT::TIOFeatures")?;
    }
    let c = r.cursor();
    // fOffset, fMaxBaskets, fSplitLevel (3 × i32)
    c.skip(3 * 4).map_err(bad)?;
    let entries = c.i64().map_err(bad)?;
    // [fFirstEntry,] fTotBytes, fZipBytes
    let rest = if part.version >= 11 { 3 } else { 2 };
    c.skip(rest * 8).map_err(bad)?;
    let branches = branch_array(r)?;
    let leaves = obj_array(r)?
        .into_iter()
        .filter_map(|o| match o {
            Object::Leaf(l) => Some(l),
            _ => None,
        })
        .collect();
    r.end(&part, "TBranch")?;
    Ok(BranchMeta {
        name,
        entries,
        leaves,
        branches,
        element: None,
    })
}

fn branch_element(r: &mut ObjectReader) -> Result<BranchMeta, Failure> {
    let part = r.part("TBranchElement")?;
    if !(8..=10).contains(&part.version) {
        return Err(format!(
            "TBranchElement version {} is not supported (8 to 10)",
            part.version
        ));
    }
    let mut b = branch(r)?;
    let class_name = r.string("fClassName")?;
    r.string("fParentName")?;
    r.string("fClonesName")?;
    let bad = |_| format!("branch '{}' is cut short", b.name);
    let c = r.cursor();
    c.u32().map_err(bad)?; // fCheckSum
    match part.version {
        10 => c.skip(2),
        _ => c.skip(4),
    }
    .map_err(bad)?; // fClassVersion
    c.i32().map_err(bad)?; // fID
    let kind = c.i32().map_err(bad)?;
    let streamer_type = c.i32().map_err(bad)?;
    c.i32().map_err(bad)?; // fMaximum
    pointer(r)?; // fBranchCount
    pointer(r)?; // fBranchCount2
    r.end(&part, "TBranchElement")?;
    b.element = Some(ElementMeta {
        class_name,
        kind,
        streamer_type,
    });
    Ok(b)
}

fn leaf(r: &mut ObjectReader, class: &str) -> Result<LeafMeta, Failure> {
    let part = r.part(class)?;
    let base = r.part("TLeaf")?;
    let (_, title) = r.named()?;
    let bad = |_| format!("leaf '{title}' is cut short");
    let c = r.cursor();
    c.skip(3 * 4 + 1).map_err(bad)?; // fLen, fLenType, fOffset, fIsRange
    let unsigned = c.u8().map_err(bad)? != 0;
    pointer(r)?; // fLeafCount
    r.end(&base, "TLeaf")?;
    r.end(&part, class)?;
    Ok(LeafMeta {
        class: class.to_string(),
        title,
        unsigned,
    })
}

fn streamer_info(r: &mut ObjectReader) -> Result<Object, Failure> {
    let part = r.part("TStreamerInfo")?;
    let (class, _) = r.named()?;
    let bad = |_| format!("the streamer info of {class} is cut short");
    r.cursor().skip(4 + 4).map_err(bad)?; // fCheckSum, fClassVersion
    let members = match pointer(r)? {
        Some(Object::Array(elements)) => elements
            .into_iter()
            .filter_map(|e| match e {
                Object::Member(name, m) => Some((name, m)),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    };
    r.end(&part, "TStreamerInfo")?;
    Ok(Object::Class(class, members))
}

fn streamer_element(r: &mut ObjectReader) -> Result<(String, MemberType), Failure> {
    let part = r.part("TStreamerElement subclass")?;
    let base = r.part("TStreamerElement")?;
    let (name, _) = r.named()?;
    let bad = |_| format!("the streamer element {name} is cut short");
    let c = r.cursor();
    c.skip(3 * 4).map_err(bad)?; // fType, fSize, fArrayLength
    let array_dims = c.i32().map_err(bad)?;
    let max_index = match base.version {
        1 => c.i32().map_err(bad)?.max(0) as usize,
        _ => 5,
    };
    c.skip(4 * max_index).map_err(bad)?;
    let type_name = r.string("a streamer element's type name")?;
    r.end(&base, "TStreamerElement")?;
    r.end(&part, "TStreamerElement subclass")?;
    Ok((
        name,
        MemberType {
            type_name,
            array_dims,
        },
    ))
}
