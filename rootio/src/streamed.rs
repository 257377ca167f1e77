//! ROOT's object serialization, as `TBufferFile` writes it: each class's part of an object
//! starts with a byte count and a version, and a pointer to an object is a null, a reference
//! to one already read, or a class (new, with its name, or one named before) and the object.
//!
//! Only what a tree's metadata needs is read; anything else is skipped by its byte count, which
//! is also how a reader of an older or newer class version than this one knows stays in step.

use crate::bytes::{Cursor, ShortRead};
use std::collections::HashMap;

/// Set in the first word of a class's part when that word is a byte count.
const BYTE_COUNT: u32 = 0x4000_0000;
/// Set in a pointer's tag when it names a class (else it refers to an object).
const CLASS_TAG: u32 = 0x8000_0000;
/// The tag of a class not seen before in this buffer; its name follows.
const NEW_CLASS: u32 = 0xFFFF_FFFF;
/// ROOT counts positions in its reference map from 2 before the buffer's start.
const MAP_OFFSET: usize = 2;
/// `TObject::fBits` bit of an object referenced by a `TRef`: a process id follows.
const IS_REFERENCED: u32 = 1 << 4;
/// Objects inside objects deeper than this are refused (a tree's metadata nests a few levels;
/// a damaged file must not exhaust the stack).
const MAX_DEPTH: usize = 64;

/// A failed read: what was being read, and why.
pub(crate) type Failure = String;

fn short(what: &str) -> impl Fn(ShortRead) -> Failure + '_ {
    move |_| format!("{what} is cut short")
}

/// A class's part of an object: its version, and where the part ends.
pub(crate) struct Part {
    /// The class version.
    pub version: i16,
    end: Option<usize>,
}

/// Reads serialized objects from one uncompressed key payload.
pub(crate) struct ObjectReader<'a> {
    c: Cursor<'a>,
    /// Bytes of the key before the payload: positions in the reference map count from there.
    key_len: usize,
    /// Class names by their tag, as they appear.
    classes: HashMap<usize, String>,
    /// Pointers being read, one inside the other.
    depth: usize,
}

impl<'a> ObjectReader<'a> {
    /// A reader of `payload`, the object after a key of `key_len` bytes.
    pub(crate) fn new(payload: &'a [u8], key_len: usize) -> Self {
        ObjectReader {
            c: Cursor::new(payload),
            key_len,
            classes: HashMap::new(),
            depth: 0,
        }
    }

    /// The cursor, for the plain numbers and strings between the headers.
    pub(crate) fn cursor(&mut self) -> &mut Cursor<'a> {
        &mut self.c
    }

    /// A class part's header: a byte count (if the writer gave one) and the version.
    pub(crate) fn part(&mut self, class: &str) -> Result<Part, Failure> {
        let start = self.c.pos();
        let first = self.c.u32().map_err(short(class))?;
        if first & BYTE_COUNT == 0 {
            self.c.set_pos(start);
            let version = self.c.i16().map_err(short(class))?;
            return Ok(Part { version, end: None });
        }
        let end = start + 4 + (first & !BYTE_COUNT) as usize;
        let version = self.c.i16().map_err(short(class))?;
        Ok(Part {
            version,
            end: Some(end),
        })
    }

    /// Moves past the end of a class part, whatever of it was read.
    pub(crate) fn end(&mut self, part: &Part, class: &str) -> Result<(), Failure> {
        if let Some(end) = part.end {
            if end < self.c.pos() {
                return Err(format!(
                    "{class} (version {}) holds more than its byte count says",
                    part.version
                ));
            }
            self.c.set_pos(end);
        }
        Ok(())
    }

    /// Skips a whole class part (a base class whose members are not needed).
    pub(crate) fn skip_part(&mut self, class: &str) -> Result<(), Failure> {
        let part = self.part(class)?;
        match part.end {
            Some(_) => self.end(&part, class),
            None => Err(format!(
                "{class} has no byte count, so it cannot be skipped"
            )),
        }
    }

    /// A `TObject`: its version, unique id and bits (and the process id of a referenced one).
    pub(crate) fn object_base(&mut self) -> Result<(), Failure> {
        let part = self.part("TObject")?;
        let c = &mut self.c;
        c.u32().map_err(short("TObject"))?;
        let bits = c.u32().map_err(short("TObject"))?;
        if bits & IS_REFERENCED != 0 {
            c.skip(2).map_err(short("TObject"))?;
        }
        self.end(&part, "TObject")
    }

    /// A `TNamed`: its name and title.
    pub(crate) fn named(&mut self) -> Result<(String, String), Failure> {
        let part = self.part("TNamed")?;
        self.object_base()?;
        let name = self.string("TNamed's name")?;
        let title = self.string("TNamed's title")?;
        self.end(&part, "TNamed")?;
        Ok((name, title))
    }

    /// A `TString`.
    pub(crate) fn string(&mut self, what: &str) -> Result<String, Failure> {
        self.c.string().map_err(short(what))
    }

    /// A pointer to an object: `None` for a null or a reference to one already read, else the
    /// object's class name and what `read` makes of it (`read` is given the class name and
    /// may leave the object unread: the reader moves past its end either way).
    pub(crate) fn pointer<T>(
        &mut self,
        read: &mut dyn FnMut(&mut Self, &str) -> Result<T, Failure>,
    ) -> Result<Option<T>, Failure> {
        let start = self.c.pos();
        let first = self.c.u32().map_err(short("an object pointer"))?;
        if first == NEW_CLASS || (first & BYTE_COUNT == 0 && first & CLASS_TAG != 0) {
            return Err(format!(
                "an object at byte {start} is written without a byte count (a pre-ROOT-4 file?)"
            ));
        }
        if first & BYTE_COUNT == 0 {
            return Ok(None);
        }
        let end = start + 4 + (first & !BYTE_COUNT) as usize;
        let tag_at = self.c.pos();
        let tag = self.c.u32().map_err(short("an object pointer"))?;
        if tag & CLASS_TAG == 0 {
            return Ok(None);
        }
        let class = match tag {
            NEW_CLASS => {
                let name = self.c.c_string().map_err(short("a class name"))?;
                self.classes
                    .insert(tag_at + self.key_len + MAP_OFFSET, name.clone());
                name
            }
            _ => {
                let at = (tag & !CLASS_TAG) as usize;
                self.classes.get(&at).cloned().ok_or_else(|| {
                    format!("an object at byte {start} refers to an unknown class (tag {at})")
                })?
            }
        };
        if self.depth == MAX_DEPTH {
            return Err(format!(
                "objects nest more than {MAX_DEPTH} deep at byte {start} (a damaged file?)"
            ));
        }
        self.depth += 1;
        let value = read(self, &class);
        self.depth -= 1;
        let value = value?;
        if end < self.c.pos() {
            return Err(format!(
                "the {class} at byte {start} holds more than its byte count says"
            ));
        }
        self.c.set_pos(end);
        Ok(Some(value))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `TNamed` behind a new-class pointer, then a second pointer naming the class by tag,
    /// then a null pointer; each object's bytes as ROOT lays them out.
    fn two_named_and_a_null() -> Vec<u8> {
        fn named(name: &str) -> Vec<u8> {
            let mut body = vec![0, 1]; // TNamed version 1
            body.extend([0, 1, 0, 0, 0, 0, 0, 0, 0, 0]); // TObject v1, id, bits
            body.push(name.len() as u8);
            body.extend(name.bytes());
            body.push(0); // empty title
            let mut out = (BYTE_COUNT | body.len() as u32).to_be_bytes().to_vec();
            out.extend(body);
            out
        }
        let mut buf = Vec::new();
        let first = named("a");
        let mut body = NEW_CLASS.to_be_bytes().to_vec();
        body.extend(b"TNamed\0");
        body.extend(&first);
        buf.extend((BYTE_COUNT | body.len() as u32).to_be_bytes());
        buf.extend(body);
        // the class tag: where NEW_CLASS was, plus the key length (0) and the map offset
        let tag = CLASS_TAG | (4 + MAP_OFFSET) as u32;
        let second = named("bb");
        let mut body = tag.to_be_bytes().to_vec();
        body.extend(&second);
        buf.extend((BYTE_COUNT | body.len() as u32).to_be_bytes());
        buf.extend(body);
        buf.extend(0u32.to_be_bytes());
        buf
    }

    #[test]
    fn pointers_name_their_class_once_and_refer_to_it_after() {
        let buf = two_named_and_a_null();
        let mut r = ObjectReader::new(&buf, 0);
        let mut names = Vec::new();
        for _ in 0..3 {
            let got = r
                .pointer(&mut |r, class| {
                    assert_eq!(class, "TNamed");
                    Ok(r.named()?.0)
                })
                .unwrap();
            names.push(got);
        }
        assert_eq!(names, [Some("a".to_string()), Some("bb".to_string()), None]);
        assert!(r.cursor().u8().is_err(), "all bytes read");
    }

    #[test]
    fn an_unread_object_is_skipped_and_a_cut_one_is_reported() {
        let buf = two_named_and_a_null();
        let mut r = ObjectReader::new(&buf, 0);
        assert_eq!(r.pointer(&mut |_, _| Ok(())).unwrap(), Some(()));
        let second = r.pointer(&mut |r, _| Ok(r.named()?.0)).unwrap();
        assert_eq!(second.as_deref(), Some("bb"));
        let cut = &buf[..buf.len() - 10];
        let mut r = ObjectReader::new(cut, 0);
        r.pointer(&mut |_, _| Ok(())).unwrap();
        let e = r.pointer(&mut |r, _| Ok(r.named()?.0)).unwrap_err();
        assert!(e.contains("cut short"), "{e}");
    }
}
