//! `TRefArray` members of split collections (Delphes' `ParticleFlowCandidate.Particles`,
//! `Jet.Constituents`): per entry, one `TRefArray` per object of the collection, one after
//! another, each as `TRefArray::Streamer` writes it.
//!
//! An array is its byte count and version, a `TObject` (version, unique id, bits), its name
//! (a `TString`), the number of references, the lower bound, the process id of the objects it
//! points to, and one unique id (`UInt_t`) per reference. The ids are those of the objects'
//! `fUniqueID` branch (`Particle.fUniqueID`), which is how a reader finds what they point to.

use crate::streamed::{Failure, ObjectReader};

/// Calls `ids` with the big-endian unique ids of each `TRefArray` in `entry`, in order;
/// returns how many arrays the entry holds.
pub(crate) fn read_ref_arrays(
    entry: &[u8],
    mut ids: impl FnMut(&[u8]) -> Result<(), Failure>,
) -> Result<usize, Failure> {
    let mut r = ObjectReader::new(entry, 0);
    let mut arrays = 0;
    while r.cursor().pos() < entry.len() {
        let part = r.part("TRefArray")?;
        r.object_base()?;
        r.string("TRefArray's name")?;
        let c = r.cursor();
        let n = c
            .i32()
            .map_err(|_| "a TRefArray's size is cut short".to_string())?;
        let n = usize::try_from(n).map_err(|_| format!("a TRefArray of {n} references"))?;
        // The lower bound and the process id, which a reader of the ids does not need.
        c.skip(6)
            .map_err(|_| "a TRefArray's header is cut short".to_string())?;
        let bytes = n
            .checked_mul(4)
            .and_then(|len| c.take(len).ok())
            .ok_or_else(|| format!("a TRefArray of {n} references is cut short"))?;
        ids(bytes)?;
        r.end(&part, "TRefArray")?;
        arrays += 1;
    }
    Ok(arrays)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `TRefArray` as ROOT writes it, with `uids`.
    fn ref_array(uids: &[u32]) -> Vec<u8> {
        let mut body = vec![0, 1]; // the class version
        body.extend([0, 1]); // TObject's version
        body.extend(0u32.to_be_bytes()); // fUniqueID
        body.extend(0x0300_0000u32.to_be_bytes()); // fBits
        body.push(0); // an empty name
        body.extend((uids.len() as i32).to_be_bytes());
        body.extend(0i32.to_be_bytes()); // the lower bound
        body.extend(1u16.to_be_bytes()); // the process id
        for uid in uids {
            body.extend(uid.to_be_bytes());
        }
        let mut out = (0x4000_0000 | body.len() as u32).to_be_bytes().to_vec();
        out.extend(body);
        out
    }

    fn read(entry: &[u8]) -> Result<Vec<Vec<u32>>, Failure> {
        let mut arrays = Vec::new();
        read_ref_arrays(entry, |ids| {
            let ids = ids.chunks_exact(4);
            arrays.push(
                ids.map(|b| u32::from_be_bytes(b.try_into().unwrap()))
                    .collect(),
            );
            Ok(())
        })?;
        Ok(arrays)
    }

    #[test]
    fn arrays_one_after_another_give_their_ids() {
        let entry = [ref_array(&[7, 7, 9]), ref_array(&[]), ref_array(&[1 << 31])].concat();
        assert_eq!(
            read(&entry).unwrap(),
            [vec![7, 7, 9], vec![], vec![1 << 31]]
        );
        assert_eq!(read(&[]).unwrap(), Vec::<Vec<u32>>::new());
    }

    #[test]
    fn a_cut_or_inconsistent_array_is_an_error() {
        let one = ref_array(&[7, 8]);
        for cut in 1..one.len() {
            assert!(read(&one[..cut]).is_err(), "cut at {cut}");
        }
        let mut negative = one.clone();
        negative[17..21].copy_from_slice(&(-1i32).to_be_bytes());
        assert!(read(&negative).unwrap_err().contains("-1 references"));
        let mut too_many = one;
        too_many[17..21].copy_from_slice(&3i32.to_be_bytes());
        assert!(
            read(&too_many).is_err(),
            "more ids than the byte count holds"
        );
    }
}
