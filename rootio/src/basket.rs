//! One basket of a branch: its entries' bytes, uncompressed, and where each entry starts.
//!
//! On disk a basket is a key (whose last 19 bytes are the `TBasket` fields: version, buffer
//! size, entry size, number of entries, `fLast`, flag) and the compressed object. Once
//! uncompressed, the entries' bytes run up to `fLast - keylen`; a basket of variable-size
//! entries (jagged arrays, `std::vector`) is followed there by its entry-offset table: a
//! count, then the offset of each entry counted from the start of the key.

use crate::bytes::Cursor;
use crate::compression::decompress;
use crate::error::{Result, RootError};
use crate::records::{Record, read_at};
use std::fs::File;
use std::path::Path;

/// Bytes of the `TBasket` fields at the end of a basket's key.
const BASKET_FIELDS: usize = 19;

/// Where one basket lies and how many entries it holds (from the file's record scan).
#[derive(Debug, Clone)]
pub struct BasketInfo {
    /// The basket's record.
    pub(crate) record: Record,
    /// Entry number of its first entry in the tree.
    pub first_entry: u64,
    /// Number of entries.
    pub entries: u64,
}

/// An uncompressed basket.
pub(crate) struct Basket {
    /// The entries' bytes.
    pub data: Vec<u8>,
    /// Start of each entry in `data` and the end of the last (entries + 1 values), when the
    /// basket has an entry-offset table.
    pub offsets: Option<Vec<usize>>,
}

/// The number of entries of the basket with this record, read from its key.
pub(crate) fn entries_of(path: &Path, record: &Record) -> Result<u64> {
    let fields = fields(&record.key).map_err(|m| RootError::branch(path, &record.name, m))?;
    Ok(fields.entries as u64)
}

struct Fields {
    entries: usize,
    last: usize,
}

fn fields(key: &[u8]) -> std::result::Result<Fields, String> {
    let start = key
        .len()
        .checked_sub(BASKET_FIELDS)
        .ok_or("basket key too short")?;
    let mut c = Cursor::new(&key[start..]);
    let bad = |_| "basket key cut short".to_string();
    let _version = c.i16().map_err(bad)?;
    let _buffer_size = c.i32().map_err(bad)?;
    let _entry_size = c.i32().map_err(bad)?;
    let entries = c.i32().map_err(bad)?;
    let last = c.i32().map_err(bad)?;
    match (usize::try_from(entries), usize::try_from(last)) {
        (Ok(entries), Ok(last)) if last >= key.len() => Ok(Fields { entries, last }),
        _ => Err(format!(
            "basket has {entries} entries and fLast = {last}: not a valid basket"
        )),
    }
}

/// Reads and uncompresses one basket.
pub(crate) fn read(file: &File, path: &Path, info: &BasketInfo) -> Result<Basket> {
    let r = &info.record;
    let fail =
        |m: String| RootError::branch(path, &r.name, format!("basket at byte {}: {m}", r.seek));
    let bytes = read_at(file, path, r.seek, r.nbytes as usize, "a basket")?;
    let keylen = r.keylen as usize;
    let f = fields(
        bytes
            .get(..keylen)
            .ok_or_else(|| fail("shorter than its key".into()))?,
    )
    .map_err(fail)?;
    if f.entries as u64 != info.entries {
        return Err(fail(format!(
            "holds {} entries, {} when the file was scanned",
            f.entries, info.entries
        )));
    }
    let objlen =
        usize::try_from(r.objlen).map_err(|_| fail(format!("object length {}", r.objlen)))?;
    let mut data = decompress(&bytes[keylen..], objlen).map_err(fail)?;
    let border = f.last - keylen;
    if border > data.len() {
        return Err(fail(format!(
            "entries end at byte {border} of {}",
            data.len()
        )));
    }
    let offsets = match data.len() > border {
        false => None,
        true => Some(entry_offsets(&data[border..], f.entries, keylen, border).map_err(fail)?),
    };
    data.truncate(border);
    Ok(Basket { data, offsets })
}

/// The entry-offset table: a count, then at least `entries` offsets from the key's start.
fn entry_offsets(
    table: &[u8],
    entries: usize,
    keylen: usize,
    border: usize,
) -> std::result::Result<Vec<usize>, String> {
    let mut c = Cursor::new(table);
    let bad = |_| "entry-offset table cut short".to_string();
    let count = c.i32().map_err(bad)?;
    if usize::try_from(count).map_or(true, |n| n < entries) {
        return Err(format!(
            "entry-offset table has {count} entries for {entries}"
        ));
    }
    // The key's entry count, not yet checked against the bytes: a damaged key must not make
    // a huge allocation (an abort, not an error, where memory is short).
    if table.len().saturating_sub(4) / 4 < entries {
        return Err("entry-offset table cut short".into());
    }
    let mut out = Vec::with_capacity(entries + 1);
    for i in 0..entries {
        let raw = c.i32().map_err(bad)?;
        let offset = usize::try_from(raw)
            .ok()
            .and_then(|o| o.checked_sub(keylen))
            .filter(|&o| o <= border && out.last().is_none_or(|&prev| prev <= o))
            .ok_or_else(|| format!("entry {i} starts at an invalid offset {raw}"))?;
        out.push(offset);
    }
    out.push(border);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_offsets_are_checked() {
        let table: Vec<u8> = [3i32, 10, 14, 22]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        assert_eq!(entry_offsets(&table, 3, 10, 20).unwrap(), [0, 4, 12, 20]);
        assert!(
            entry_offsets(&table, 3, 10, 11)
                .unwrap_err()
                .contains("entry 2")
        );
        assert!(
            entry_offsets(&table, 4, 10, 20)
                .unwrap_err()
                .contains("3 entries for 4")
        );
        assert!(
            entry_offsets(&table[..8], 3, 10, 20)
                .unwrap_err()
                .contains("cut short")
        );
    }

    #[test]
    fn a_damaged_entry_count_is_an_error_before_any_allocation() {
        // A key claiming 2³¹ − 1 entries over a table of three: refused from the table's
        // length, not after asking for 16 GiB of offsets.
        let mut table: Vec<u8> = i32::MAX.to_be_bytes().to_vec();
        table.extend([10i32, 14, 22].iter().flat_map(|v| v.to_be_bytes()));
        let (result, largest) = crate::allocations::largest_allocation(|| {
            entry_offsets(&table, i32::MAX as usize, 10, 20)
        });
        let err = result.unwrap_err();
        assert!(err.contains("cut short"), "{err}");
        assert!(largest < 1 << 20, "asked for {largest} bytes");
    }
}
