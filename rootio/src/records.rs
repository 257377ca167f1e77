//! The records of a ROOT file: its header, then a sequence of keyed records (objects, baskets)
//! and free gaps from `fBEGIN` to `fEND`.
//!
//! Walking that sequence is how ROOT itself recovers a file (`TFile::Recover`); here it finds
//! every basket of a tree's branches without parsing the baskets' table inside the `TTree`
//! object. A deleted record is a gap whose length is stored negated, and is skipped.

use crate::bytes::{Cursor, ShortRead};
use crate::error::{Result, RootError};
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;

/// The key of one record.
#[derive(Debug, Clone)]
pub(crate) struct Record {
    /// Class of the object (`TTree`, `TBasket`, ...).
    pub class: String,
    /// Its name (a basket: the branch).
    pub name: String,
    /// Its title (a basket: the tree).
    pub title: String,
    /// Cycle number.
    pub cycle: i16,
    /// Offset of the record in the file.
    pub seek: i64,
    /// Offset of the directory that holds it.
    pub seek_dir: i64,
    /// Bytes on disk, key included.
    pub nbytes: i32,
    /// Bytes of the object once uncompressed.
    pub objlen: i32,
    /// Bytes of the key (for a basket, its `TBasket` fields included).
    pub keylen: i16,
    /// The key's bytes.
    pub key: Vec<u8>,
}

/// Reads `len` bytes at `offset`, naming the file and what was being read on failure.
pub(crate) fn read_at(
    file: &File,
    path: &Path,
    offset: i64,
    len: usize,
    what: &str,
) -> Result<Vec<u8>> {
    let offset = u64::try_from(offset)
        .map_err(|_| RootError::file(path, format!("{what}: negative offset {offset}")))?;
    let mut buf = vec![0u8; len];
    file.read_exact_at(&mut buf, offset).map_err(|e| {
        RootError::file(
            path,
            format!("cannot read {what} ({len} bytes at byte {offset}): {e} (truncated file?)"),
        )
    })?;
    Ok(buf)
}

fn corrupt(path: &Path, what: String) -> RootError {
    RootError::file(path, format!("not a readable ROOT file: {what}"))
}

/// The file's records, in file order.
pub(crate) fn scan(file: &File, path: &Path) -> Result<Vec<Record>> {
    let size = file
        .metadata()
        .map_err(|e| RootError::file(path, format!("cannot read: {e}")))?
        .len() as i64;
    let head = read_at(
        file,
        path,
        0,
        64.min(size.max(0) as usize),
        "the file header",
    )?;
    if head.len() < 4 || &head[..4] != b"root" {
        return Err(corrupt(path, "it does not start with 'root'".into()));
    }
    let short = |_: ShortRead| {
        corrupt(
            path,
            "the file header is cut short (truncated file?)".into(),
        )
    };
    let mut c = Cursor::new(&head[4..]);
    let version = c.i32().map_err(short)?;
    let big = version >= 1_000_000;
    let begin = i64::from(c.i32().map_err(short)?);
    let end = c.seek(big).map_err(short)?;
    let seek_free = c.seek(big).map_err(short)?;
    let nbytes_free = c.i32().map_err(short)?;
    if end > size {
        return Err(RootError::file(
            path,
            format!(
                "truncated: the file has {size} bytes but its header says it ends at byte {end}"
            ),
        ));
    }
    let free = free_segments(file, path, seek_free, nbytes_free, end)?;
    let mut records = Vec::new();
    let mut pos = begin;
    while pos < end {
        if let Some(&(_, last)) = free
            .iter()
            .find(|(first, last)| (*first..=*last).contains(&pos))
        {
            pos = last + 1;
            continue;
        }
        let first = read_at(
            file,
            path,
            pos,
            18.min((end - pos) as usize),
            "a record key",
        )?;
        let mut c = Cursor::new(&first);
        let nbytes = c
            .i32()
            .map_err(|_| corrupt(path, format!("record at byte {pos} is cut short")))?;
        if nbytes < 0 {
            pos += -i64::from(nbytes);
            continue;
        }
        if nbytes == 0 || pos + i64::from(nbytes) > end {
            return Err(corrupt(
                path,
                format!("record at byte {pos} claims {nbytes} bytes, past the end at {end}"),
            ));
        }
        let keylen = first
            .get(14..16)
            .map(|b| i16::from_be_bytes([b[0], b[1]]))
            .filter(|&k| k > 0 && i32::from(k) <= nbytes)
            .ok_or_else(|| {
                corrupt(
                    path,
                    format!("record at byte {pos} has no valid key length"),
                )
            })?;
        let key = read_at(file, path, pos, keylen as usize, "a record key")?;
        let record = parse_key(key, pos).map_err(|_| {
            corrupt(
                path,
                format!("the key of the record at byte {pos} is cut short"),
            )
        })?;
        records.push(record);
        pos += i64::from(nbytes);
    }
    Ok(records)
}

/// The free gaps `(first, last)` of the file, from its free-segments record (writers such as
/// uproot leave reserved space there that holds no record).
fn free_segments(
    file: &File,
    path: &Path,
    seek: i64,
    nbytes: i32,
    end: i64,
) -> Result<Vec<(i64, i64)>> {
    if seek <= 0 || nbytes <= 0 || seek + i64::from(nbytes) > end {
        return Ok(Vec::new());
    }
    let bytes = read_at(file, path, seek, nbytes as usize, "the free-segments list")?;
    let bad = |_: ShortRead| corrupt(path, "the free-segments list is cut short".into());
    let keylen = Cursor::new(bytes.get(14..).unwrap_or_default())
        .i16()
        .map_err(bad)?;
    let mut c = Cursor::new(bytes.get(keylen.max(0) as usize..).unwrap_or_default());
    let mut out = Vec::new();
    while let Ok(version) = c.i16() {
        let big = version > 1000;
        out.push((c.seek(big).map_err(bad)?, c.seek(big).map_err(bad)?));
    }
    Ok(out)
}

fn parse_key(key: Vec<u8>, seek: i64) -> std::result::Result<Record, ShortRead> {
    let mut c = Cursor::new(&key);
    let nbytes = c.i32()?;
    let version = c.i16()?;
    let objlen = c.i32()?;
    let _datime = c.i32()?;
    let keylen = c.i16()?;
    let cycle = c.i16()?;
    let big = version > 1000;
    let _seek_key = c.seek(big)?;
    let seek_dir = c.seek(big)?;
    let (class, name, title) = (c.string()?, c.string()?, c.string()?);
    Ok(Record {
        class,
        name,
        title,
        cycle,
        seek,
        seek_dir,
        nbytes,
        objlen,
        keylen,
        key,
    })
}
