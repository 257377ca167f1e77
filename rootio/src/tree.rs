//! A TTree opened for reading: its branches, their layouts and where their baskets are.
//!
//! The tree's metadata (branches, sub-branches, leaves, entry counts) is read from the `TTree`
//! object itself (`crate::meta`), the type of a collection's member from the streamer info;
//! the baskets
//! are found by walking the file's records ([`crate::records`]): those of class `TBasket`
//! titled with the tree's name and in the tree's directory, in file order, which is the order
//! ROOT writes a branch's baskets in. Their entry counts must add up to the branch's, which
//! catches what this cannot read (baskets kept inside the `TTree` object by a file that was
//! not closed).
//!
//! A [`RootTree`] is plain data plus an open file handle: it is `Send + Sync`, and any thread
//! can read any entry range of it ([`RootTree::read`]).

use crate::basket::{self, BasketInfo};
use crate::compression::decompress;
use crate::error::{Result, RootError};
use crate::layout::{self, Layout};
use crate::meta::{self, MemberTypes};
use crate::records::{self, Record, read_at};
use arrow::datatypes::{Field, Schema, SchemaRef};
use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One branch: top-level, or a sub-branch of a split object or collection (`Coll.Member`).
#[derive(Debug, Clone)]
pub struct BranchInfo {
    /// Its name.
    pub name: String,
    /// Its C++ type as ROOT names it (`float`, `float[]`, `vector<int>`).
    pub type_name: String,
    /// How to read it, or why it cannot be read.
    pub layout: std::result::Result<Layout, String>,
    /// Its baskets in entry order.
    pub(crate) baskets: Vec<BasketInfo>,
}

/// A tree of one file.
#[derive(Debug)]
pub struct RootTree {
    pub(crate) path: PathBuf,
    pub(crate) file: File,
    name: String,
    entries: u64,
    branches: Vec<BranchInfo>,
}

/// One branch as the tree's metadata describes it.
struct Described {
    name: String,
    type_name: String,
    entries: i64,
    layout: std::result::Result<Layout, String>,
}

/// The uncompressed object of a keyed record.
pub(crate) fn payload(file: &File, path: &Path, r: &Record, what: &str) -> Result<Vec<u8>> {
    let bytes = read_at(file, path, r.seek, r.nbytes as usize, what)?;
    let keylen = r.keylen as usize;
    let objlen = usize::try_from(r.objlen)
        .map_err(|_| RootError::file(path, format!("{what}: object length {}", r.objlen)))?;
    let data = bytes
        .get(keylen..)
        .ok_or_else(|| RootError::file(path, format!("{what} is shorter than its key")))?;
    decompress(data, objlen).map_err(|e| RootError::file(path, format!("{what}: {e}")))
}

/// The tree's branches and sub-branches, in the tree's order (each before its sub-branches).
fn describe(
    file: &File,
    path: &Path,
    records: &[Record],
    key: &Record,
) -> Result<(i64, Vec<Described>)> {
    let tree = &key.name;
    let what = format!("tree '{tree}'");
    let data = payload(file, path, key, &what)?;
    let meta = meta::read_tree(&data, key.keylen as usize)
        .map_err(|e| RootError::file(path, format!("cannot read {what}: {e}")))?;
    let members = member_types(file, path, records)?;
    let mut out = Vec::new();
    flatten(&meta.branches, &members, &mut out);
    Ok((meta.entries, out))
}

fn flatten(branches: &[meta::BranchMeta], members: &MemberTypes, out: &mut Vec<Described>) {
    for b in branches {
        let (type_name, layout) = layout::describe(b, members);
        out.push(Described {
            name: b.name.clone(),
            type_name,
            entries: b.entries,
            layout,
        });
        flatten(&b.branches, members, out);
    }
}

/// The members of the file's classes, from its streamer info (files without one have none).
fn member_types(file: &File, path: &Path, records: &[Record]) -> Result<MemberTypes> {
    let Some(info) = records
        .iter()
        .find(|r| r.class == "TList" && r.name == "StreamerInfo")
    else {
        return Ok(MemberTypes::new());
    };
    let data = payload(file, path, info, "the streamer info")?;
    meta::read_member_types(&data, info.keylen as usize)
        .map_err(|e| RootError::file(path, format!("cannot read the streamer info: {e}")))
}

/// The names of the file's `TTree` records, each once, in the file's order.
fn names_of_trees(records: &[Record]) -> Vec<&str> {
    let mut names: Vec<&str> = Vec::new();
    for r in records.iter().filter(|r| r.class == "TTree") {
        if !names.contains(&r.name.as_str()) {
            names.push(&r.name);
        }
    }
    names
}

/// The names of the trees in the ROOT file at `path` (each once, whatever its cycles).
pub fn tree_names(path: impl AsRef<Path>) -> Result<Vec<String>> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| RootError::file(path, format!("cannot open: {e}")))?;
    let records = records::scan(&file, path)?;
    Ok(names_of_trees(&records)
        .into_iter()
        .map(str::to_string)
        .collect())
}

/// The key of the tree: the highest cycle of that name among the file's `TTree` records.
fn tree_record<'a>(path: &Path, records: &'a [Record], tree: &str) -> Result<&'a Record> {
    if let Some(r) = records
        .iter()
        .filter(|r| r.class == "TTree" && r.name == tree)
        .max_by_key(|r| r.cycle)
    {
        return Ok(r);
    }
    let names = names_of_trees(records);
    let hint = match names.is_empty() {
        true => " (it has no TTree at all)".to_string(),
        false => format!(" (its trees: {})", names.join(", ")),
    };
    Err(RootError::NoTree {
        file: path.to_path_buf(),
        tree: tree.to_string(),
        hint,
    })
}

impl RootTree {
    /// Opens tree `tree` of the file at `path`.
    pub fn open(path: impl AsRef<Path>, tree: &str) -> Result<RootTree> {
        let path = path.as_ref();
        let file =
            File::open(path).map_err(|e| RootError::file(path, format!("cannot open: {e}")))?;
        let records = records::scan(&file, path)?;
        let key = tree_record(path, &records, tree)?;
        let (entries, described) = describe(&file, path, &records, key)?;
        let mut baskets: HashMap<&str, Vec<&Record>> = HashMap::new();
        for r in &records {
            if r.class == "TBasket" && r.title == tree && r.seek_dir == key.seek_dir {
                baskets.entry(r.name.as_str()).or_default().push(r);
            }
        }
        let entries = u64::try_from(entries)
            .map_err(|_| RootError::file(path, format!("tree '{tree}' has {entries} entries")))?;
        let mut branches = Vec::with_capacity(described.len());
        for d in described {
            let found = baskets.remove(d.name.as_str()).unwrap_or_default();
            let baskets = match d.layout {
                Ok(_) => place_baskets(path, &d, entries, found)?,
                Err(_) => Vec::new(),
            };
            branches.push(BranchInfo {
                name: d.name,
                type_name: d.type_name,
                layout: d.layout,
                baskets,
            });
        }
        Ok(RootTree {
            path: path.to_path_buf(),
            file,
            name: tree.to_string(),
            entries,
            branches,
        })
    }

    /// The file it reads.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The tree's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of entries (events).
    pub fn entries(&self) -> u64 {
        self.entries
    }

    /// All branches and sub-branches, readable or not, in the tree's order.
    pub fn branches(&self) -> &[BranchInfo] {
        &self.branches
    }

    /// The index of branch `name`.
    pub fn branch_index(&self, name: &str) -> Option<usize> {
        self.branches.iter().position(|b| b.name == name)
    }

    /// The error for a branch it does not have; `hint` is a suggestion (" (did you mean 'x'?)").
    pub fn no_branch(&self, name: &str, hint: String) -> RootError {
        RootError::NoBranch {
            file: self.path.clone(),
            tree: self.name.clone(),
            branch: name.to_string(),
            hint,
        }
    }

    /// The Arrow schema of the given branches, in that order; an unreadable one is an error.
    pub fn schema(&self, columns: &[usize]) -> Result<SchemaRef> {
        let mut fields = Vec::with_capacity(columns.len());
        for &i in columns {
            let b = &self.branches[i];
            let layout = b
                .layout
                .as_ref()
                .map_err(|e| RootError::branch(&self.path, &b.name, e.clone()))?;
            fields.push(Field::new(&b.name, layout.data_type(), false));
        }
        Ok(Arc::new(Schema::new(fields)))
    }

    /// Where a batch of at most `max_rows` entries from `start` should end: at the last entry
    /// in reach where every one of `columns` starts a basket (a cluster boundary), so that no
    /// basket is uncompressed by two batches; else after `max_rows` entries.
    pub fn batch_end(&self, columns: &[usize], start: u64, max_rows: u64) -> u64 {
        let limit = start.saturating_add(max_rows).min(self.entries);
        let Some((&first, rest)) = columns.split_first() else {
            return limit;
        };
        let starts_basket = |i: usize, entry: u64| {
            self.branches[i]
                .baskets
                .binary_search_by_key(&entry, |k| k.first_entry)
                .is_ok()
        };
        let boundaries = self.branches[first].baskets.iter().map(|k| k.first_entry);
        boundaries
            .chain([self.entries])
            .filter(|&e| e > start && e <= limit)
            .filter(|&e| e == self.entries || rest.iter().all(|&i| starts_basket(i, e)))
            .max()
            .unwrap_or(limit)
    }

    /// The indices of every readable branch.
    pub fn readable(&self) -> Vec<usize> {
        (0..self.branches.len())
            .filter(|&i| self.branches[i].layout.is_ok())
            .collect()
    }
}

/// Assigns entry ranges to a branch's baskets (in file order) and checks they cover the tree.
fn place_baskets(
    path: &Path,
    d: &Described,
    tree_entries: u64,
    found: Vec<&Record>,
) -> Result<Vec<BasketInfo>> {
    let mut out = Vec::with_capacity(found.len());
    let mut first = 0u64;
    for r in found {
        let entries = basket::entries_of(path, r)?;
        out.push(BasketInfo {
            record: r.clone(),
            first_entry: first,
            entries,
        });
        first += entries;
    }
    if first != tree_entries || d.entries as u64 != tree_entries {
        return Err(RootError::branch(
            path,
            &d.name,
            format!(
                "its baskets in the file hold {first} entries, but the branch has {} and the tree {tree_entries} \
                 (baskets kept inside the TTree record, as a file that was not closed leaves them, are not supported)",
                d.entries
            ),
        ));
    }
    Ok(out)
}
