//! A big-endian reader over a byte slice that reports running off its end instead of panicking.

/// Reads ROOT's big-endian numbers and strings from a slice.
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

/// The slice ended before the value did.
#[derive(Debug)]
pub(crate) struct ShortRead;

impl<'a> Cursor<'a> {
    /// A cursor at the start of `buf`.
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Cursor { buf, pos: 0 }
    }

    /// The next `n` bytes.
    pub(crate) fn take(&mut self, n: usize) -> Result<&'a [u8], ShortRead> {
        let end = self.pos.checked_add(n).ok_or(ShortRead)?;
        let bytes = self.buf.get(self.pos..end).ok_or(ShortRead)?;
        self.pos = end;
        Ok(bytes)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], ShortRead> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// Where the next read starts.
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// Moves to byte `pos` (at most the end: a later read then reports the short read).
    pub(crate) fn set_pos(&mut self, pos: usize) {
        self.pos = pos.min(self.buf.len());
    }

    /// Skips `n` bytes.
    pub(crate) fn skip(&mut self, n: usize) -> Result<(), ShortRead> {
        self.take(n).map(|_| ())
    }

    /// One byte.
    pub(crate) fn u8(&mut self) -> Result<u8, ShortRead> {
        Ok(self.array::<1>()?[0])
    }

    /// A big-endian i16.
    pub(crate) fn i16(&mut self) -> Result<i16, ShortRead> {
        self.array().map(i16::from_be_bytes)
    }

    /// A big-endian i32.
    pub(crate) fn i32(&mut self) -> Result<i32, ShortRead> {
        self.array().map(i32::from_be_bytes)
    }

    /// A big-endian u32.
    pub(crate) fn u32(&mut self) -> Result<u32, ShortRead> {
        self.array().map(u32::from_be_bytes)
    }

    /// A big-endian i64.
    pub(crate) fn i64(&mut self) -> Result<i64, ShortRead> {
        self.array().map(i64::from_be_bytes)
    }

    /// A file offset: 64-bit in big files, 32-bit otherwise.
    pub(crate) fn seek(&mut self, big: bool) -> Result<i64, ShortRead> {
        match big {
            true => self.i64(),
            false => self.i32().map(i64::from),
        }
    }

    /// A `TString`: one length byte (255: a 4-byte length follows), then the bytes.
    pub(crate) fn string(&mut self) -> Result<String, ShortRead> {
        let len = match self.u8()? {
            255 => usize::try_from(self.i32()?).map_err(|_| ShortRead)?,
            n => usize::from(n),
        };
        Ok(String::from_utf8_lossy(self.take(len)?).into_owned())
    }

    /// A C string: the bytes up to a zero byte, which is skipped.
    pub(crate) fn c_string(&mut self) -> Result<String, ShortRead> {
        let rest = &self.buf[self.pos..];
        let len = rest.iter().position(|&b| b == 0).ok_or(ShortRead)?;
        self.pos += len + 1;
        Ok(String::from_utf8_lossy(&rest[..len]).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_big_endian_and_stops_at_the_end() {
        let buf = [0x00, 0x01, 0xff, 0xff, 0xff, 0xfe, 2, b'h', b'i', 7];
        let mut c = Cursor::new(&buf);
        assert_eq!(c.i16().unwrap(), 1);
        assert_eq!(c.i32().unwrap(), -2);
        assert_eq!(c.string().unwrap(), "hi");
        assert!(c.i16().is_err());
        assert_eq!(c.u8().unwrap(), 7);
        assert!(c.u8().is_err());
    }
}
