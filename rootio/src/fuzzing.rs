//! Entry points for the fuzz targets of `rootio/fuzz` (feature `fuzzing`, off in every
//! build of the project itself).
//!
//! Why: a file's metadata (the `TTree` object, the streamer info) is compressed on disk, so
//! a fuzzer that changes bytes of a file mostly meets the decompressor's checks. These take
//! the uncompressed payloads, as the reader has them after decompressing.

use crate::records::{Record, scan};
use crate::tree::payload;
use crate::{Result, RootTree};
use std::fs::File;
use std::path::Path;

/// The metadata parsers on one fuzz input: a key length (2 bytes, big-endian), then the
/// payload of a `TTree` or `StreamerInfo` key. Parsed as both, and as the entry of a
/// `TRefArray` member and of a `TLorentzVector` one; any result is a pass, a panic or a hang
/// is a finding.
pub fn parse_metadata(input: &[u8]) {
    let Some((key_len, payload)) = input.split_first_chunk::<2>() else {
        return;
    };
    let key_len = usize::from(u16::from_be_bytes(*key_len));
    let _ = crate::meta::read_tree(payload, key_len);
    let _ = crate::meta::read_member_types(payload, key_len);
    let _ = crate::ref_array::read_ref_arrays(payload, |_| Ok(()));
    let _ = crate::lorentz::read_lorentz_vectors(payload, |_| ());
}

/// Seeds for [`parse_metadata`]: each `TTree` and `StreamerInfo` key of the file at `path`,
/// as `(name, input)`.
pub fn metadata_seeds(path: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    let file =
        File::open(path).map_err(|e| crate::RootError::file(path, format!("cannot open: {e}")))?;
    let wanted = |r: &Record| r.class == "TTree" || r.name == "StreamerInfo";
    let mut seeds = Vec::new();
    for r in scan(&file, path)?.iter().filter(|r| wanted(r)) {
        let mut input = (r.keylen as u16).to_be_bytes().to_vec();
        input.extend(payload(&file, path, r, &r.name)?);
        seeds.push((format!("{}_{}", r.class, r.name), input));
    }
    Ok(seeds)
}

/// The whole reader on a file: each of `trees` opened and every readable branch read, entry
/// range by entry range, to the end or the first error.
pub fn read_file(path: &Path, trees: &[&str]) {
    for name in trees {
        let Ok(tree) = RootTree::open(path, name) else {
            continue;
        };
        let columns = tree.readable();
        let mut start = 0;
        while start < tree.entries() {
            let end = tree.batch_end(&columns, start, 16);
            if end <= start || tree.read(&columns, start, (end - start) as usize).is_err() {
                break;
            }
            start = end;
        }
    }
}
