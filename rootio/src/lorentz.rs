//! `TLorentzVector` members of split collections (Delphes' `Jet.SoftDroppedP4[5]`,
//! `Jet.TrimmedP4[5]`, `GenJet.SoftDroppedJet`): per entry, the vectors of every object, one
//! after another, each as `TLorentzVector::Streamer` writes it.
//!
//! A vector is its byte count and version, a `TObject`, then its `TVector3 fP` (byte count,
//! version, `TObject`, the doubles x, y, z) and the double `fE`: 64 bytes, 66 for an object
//! a `TRef` points to (its `TObject` carries a process id).

use crate::streamed::{Failure, ObjectReader};

/// Calls `vector` with the big-endian bytes of x, y, z and t of each `TLorentzVector` in
/// `entry`, in order; returns how many the entry holds.
pub(crate) fn read_lorentz_vectors(
    entry: &[u8],
    mut vector: impl FnMut([&[u8]; 4]),
) -> Result<usize, Failure> {
    let mut r = ObjectReader::new(entry, 0);
    let mut count = 0;
    while r.cursor().pos() < entry.len() {
        let outer = r.part("TLorentzVector")?;
        r.object_base()?;
        let inner = r.part("TVector3")?;
        r.object_base()?;
        let cut = |_| "a TLorentzVector is cut short".to_string();
        let xyz = r.cursor().take(24).map_err(cut)?;
        r.end(&inner, "TVector3")?;
        let t = r.cursor().take(8).map_err(cut)?;
        r.end(&outer, "TLorentzVector")?;
        vector([&xyz[..8], &xyz[8..16], &xyz[16..], t]);
        count += 1;
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One vector as ROOT writes it (TObject bits as in the Delphes example).
    pub(crate) fn lorentz(x: f64, y: f64, z: f64, t: f64) -> Vec<u8> {
        let object = [0u8, 1, 0, 0, 0, 0, 3, 0, 0, 0];
        let mut p3 = vec![0, 3];
        p3.extend(object);
        for v in [x, y, z] {
            p3.extend(v.to_be_bytes());
        }
        let mut body = vec![0, 4];
        body.extend(object);
        body.extend((0x4000_0000u32 | p3.len() as u32).to_be_bytes());
        body.extend(p3);
        body.extend(t.to_be_bytes());
        let mut out = (0x4000_0000u32 | body.len() as u32).to_be_bytes().to_vec();
        out.extend(body);
        out
    }

    fn read(entry: &[u8]) -> Result<Vec<[f64; 4]>, Failure> {
        let mut out = Vec::new();
        read_lorentz_vectors(entry, |v| {
            out.push(v.map(|b| f64::from_be_bytes(b.try_into().unwrap())));
        })?;
        Ok(out)
    }

    #[test]
    fn vectors_one_after_another_give_their_components() {
        let mut entry = lorentz(1.0, 2.0, 3.0, 10.0);
        assert_eq!(entry.len(), 64, "as in the Delphes example");
        entry.extend(lorentz(-4.0, 0.5, 0.0, 7.0));
        let got = read(&entry).unwrap();
        assert_eq!(got, [[1.0, 2.0, 3.0, 10.0], [-4.0, 0.5, 0.0, 7.0]]);
        assert!(read(&[]).unwrap().is_empty());
    }

    #[test]
    fn a_cut_or_inconsistent_vector_is_an_error() {
        let entry = lorentz(1.0, 2.0, 3.0, 10.0);
        assert!(read(&entry[..40]).is_err());
        let mut long = entry.clone();
        long[3] -= 10; // the byte count says 10 bytes fewer than the vector holds
        assert!(
            read(&long)
                .unwrap_err()
                .contains("more than its byte count")
        );
    }
}
