//! ROOT's compressed payloads: one or more blocks, each with a 9-byte header (2-byte codec
//! tag, method byte, 3-byte little-endian compressed and uncompressed sizes). Codecs: zlib
//! (`ZL`), LZMA (`XZ`), LZ4 (`L4`, an 8-byte xxhash64 checksum then an LZ4 block; the
//! checksum is not verified, the sizes are) and ZSTD (`ZS`). ROOT's old own algorithm
//! (`CS`) is refused with a clear message.

use std::io::Read;

/// Bytes of a block header.
const HEADER: usize = 9;

/// The uncompressed object of `objlen` bytes from its bytes on disk.
pub(crate) fn decompress(payload: &[u8], objlen: usize) -> Result<Vec<u8>, String> {
    if payload.len() == objlen {
        return Ok(payload.to_vec());
    }
    // Grown block by block, as the blocks' headers say: a damaged key's object length must
    // not make a huge allocation before the data has shown it holds that much.
    let mut out = Vec::with_capacity(objlen.min(payload.len().saturating_mul(4)));
    let (mut read, mut written) = (0usize, 0usize);
    while written < objlen {
        let header = payload.get(read..read + HEADER).ok_or_else(|| {
            format!(
                "compressed data ends after {read} of {} bytes",
                payload.len()
            )
        })?;
        let size = |b: &[u8]| usize::from(b[0]) | usize::from(b[1]) << 8 | usize::from(b[2]) << 16;
        let (packed, unpacked) = (size(&header[3..6]), size(&header[6..9]));
        let src = payload
            .get(read + HEADER..read + HEADER + packed)
            .ok_or_else(|| {
                format!("a compressed block of {packed} bytes runs past the data (truncated?)")
            })?;
        if written + unpacked > objlen {
            return Err(format!(
                "blocks unpack to more than the {objlen} bytes announced"
            ));
        }
        out.resize(written + unpacked, 0);
        let tag = [header[0], header[1]];
        unpack(tag, src, &mut out[written..])
            .map_err(|e| format!("{} block: {e}", codec_name(tag)))?;
        read += HEADER + packed;
        written += unpacked;
    }
    Ok(out)
}

/// The codec's name for messages.
fn codec_name(tag: [u8; 2]) -> String {
    match &tag {
        b"ZL" => "zlib".into(),
        b"XZ" => "LZMA".into(),
        b"L4" => "LZ4".into(),
        b"ZS" => "ZSTD".into(),
        b"CS" => "old ROOT (CS)".into(),
        _ => format!(
            "unknown codec '{}'",
            String::from_utf8_lossy(&tag).escape_debug()
        ),
    }
}

/// Unpacks one block into exactly `dst`.
fn unpack(tag: [u8; 2], src: &[u8], dst: &mut [u8]) -> Result<(), String> {
    let expected = dst.len();
    let exact = |n: usize| match n == expected {
        true => Ok(()),
        false => Err(format!("unpacked {n} bytes, expected {expected}")),
    };
    match &tag {
        b"ZL" => flate2::read::ZlibDecoder::new(src)
            .read_exact(dst)
            .map_err(|e| e.to_string()),
        b"XZ" => xz2::read::XzDecoder::new(src)
            .read_exact(dst)
            .map_err(|e| e.to_string()),
        b"L4" => {
            let block = src.get(8..).ok_or("shorter than its checksum")?;
            exact(lz4_flex::block::decompress_into(block, dst).map_err(|e| e.to_string())?)
        }
        b"ZS" => exact(zstd::bulk::decompress_to_buffer(src, dst).map_err(|e| e.to_string())?),
        _ => Err("this compression is not supported (supported: zlib, LZMA, LZ4, ZSTD)".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(tag: &[u8; 2], packed: &[u8], unpacked: usize) -> Vec<u8> {
        let le3 = |n: usize| [n as u8, (n >> 8) as u8, (n >> 16) as u8];
        let mut out = tag.to_vec();
        out.push(1);
        out.extend(le3(packed.len()));
        out.extend(le3(unpacked));
        out.extend(packed);
        out
    }

    #[test]
    fn unpacks_zstd_and_lz4_blocks_in_sequence() {
        let a: Vec<u8> = (0..300u32).flat_map(|i| i.to_be_bytes()).collect();
        let b = b"second block".repeat(20);
        let mut payload = block(b"ZS", &zstd::bulk::compress(&a, 3).unwrap(), a.len());
        let mut lz4 = vec![0u8; 8];
        lz4.extend(lz4_flex::block::compress(&b));
        payload.extend(block(b"L4", &lz4, b.len()));
        let out = decompress(&payload, a.len() + b.len()).unwrap();
        assert_eq!(&out[..a.len()], &a[..]);
        assert_eq!(&out[a.len()..], &b[..]);
    }

    #[test]
    fn refuses_unknown_codecs_and_truncated_blocks() {
        let payload = block(b"CS", &[1, 2, 3], 100);
        let e = decompress(&payload, 100).unwrap_err();
        assert!(
            e.contains("old ROOT (CS)") && e.contains("not supported"),
            "{e}"
        );
        let e = decompress(&payload[..10], 100).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let e = decompress(&block(b"ZL", &[0; 4], 100), 100).unwrap_err();
        assert!(e.starts_with("zlib block"), "{e}");
    }

    #[test]
    fn a_damaged_object_length_sizes_no_buffer_before_the_blocks_show_it() {
        // A key claiming 2³¹ − 1 bytes for one block of 100.
        let payload = block(b"ZL", &[0; 4], 100);
        let (result, largest) =
            crate::allocations::largest_allocation(|| decompress(&payload, i32::MAX as usize));
        assert!(result.unwrap_err().starts_with("zlib block"));
        assert!(largest < 1 << 20, "asked for {largest} bytes");
    }
}
