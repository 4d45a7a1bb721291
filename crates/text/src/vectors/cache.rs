//! The `.ohgcache` index: one file that maps a vector file's words to rows without parsing anything at
//! load time. Little-endian throughout:
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `OHGVEC\0\x01` |
//! | 8..256 | [`Header`]: 30 u64 slots (source size and mtime, format, counts, section offsets) |
//! | matrix | `rows × dim` f32, unless the matrix is read from the source (fastText `.bin`) |
//! | offsets | `n_words + 1` u64: word `i` is `blob[offsets[i]..offsets[i+1]]` |
//! | blob | the words' UTF-8 bytes |
//! | table | open-addressing hash table, u32 slots (0 = empty, else row + 1), FNV-1a 64, linear probing |
//!
//! A duplicated word keeps its first row (as gensim does) and is counted in `duplicates`.

use std::io::{Seek, SeekFrom, Write};

pub const MAGIC: &[u8; 8] = b"OHGVEC\0\x01";
pub const HEADER_LEN: usize = 256;
const VERSION: u64 = 1;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Header {
    pub source_len: u64,
    pub source_mtime_ns: u64,
    pub format: u64,
    pub n_words: u64,
    pub dim: u64,
    pub matrix_in_source: bool,
    pub matrix_offset: u64,
    pub matrix_rows: u64,
    /// fastText subword parameters (all 0 without subwords) and `nwords`, the first bucket row.
    pub minn: u64,
    pub maxn: u64,
    pub bucket: u64,
    pub offsets_offset: u64,
    pub blob_offset: u64,
    pub blob_len: u64,
    pub table_offset: u64,
    pub table_slots: u64,
    pub duplicates: u64,
}

impl Header {
    fn slots(&self) -> [u64; 18] {
        [
            VERSION,
            self.source_len,
            self.source_mtime_ns,
            self.format,
            self.n_words,
            self.dim,
            u64::from(self.matrix_in_source),
            self.matrix_offset,
            self.matrix_rows,
            self.minn,
            self.maxn,
            self.bucket,
            self.offsets_offset,
            self.blob_offset,
            self.blob_len,
            self.table_offset,
            self.table_slots,
            self.duplicates,
        ]
    }

    /// Reads and checks the header: magic, version, and that every section lies inside `bytes`.
    pub fn read(bytes: &[u8]) -> Option<Header> {
        if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
            return None;
        }
        let s = |i: usize| u64::from_le_bytes(bytes[8 + 8 * i..16 + 8 * i].try_into().expect("8 bytes"));
        if s(0) != VERSION {
            return None;
        }
        let h = Header {
            source_len: s(1),
            source_mtime_ns: s(2),
            format: s(3),
            n_words: s(4),
            dim: s(5),
            matrix_in_source: s(6) != 0,
            matrix_offset: s(7),
            matrix_rows: s(8),
            minn: s(9),
            maxn: s(10),
            bucket: s(11),
            offsets_offset: s(12),
            blob_offset: s(13),
            blob_len: s(14),
            table_offset: s(15),
            table_slots: s(16),
            duplicates: s(17),
        };
        let len = bytes.len() as u64;
        let fits =
            |off: u64, size: Option<u64>| size.and_then(|s| off.checked_add(s)).is_some_and(|end| end <= len);
        let ok = fits(h.offsets_offset, h.n_words.checked_add(1).and_then(|n| n.checked_mul(8)))
            && fits(h.blob_offset, Some(h.blob_len))
            && fits(h.table_offset, h.table_slots.checked_mul(4))
            && h.table_slots.is_power_of_two()
            && h.table_slots > h.n_words
            && h.n_words.checked_add(h.bucket).is_some_and(|rows| rows <= h.matrix_rows)
            && (h.matrix_in_source
                || fits(h.matrix_offset, h.dim.checked_mul(4).and_then(|w| h.matrix_rows.checked_mul(w))));
        ok.then_some(h)
    }
}

pub fn fnv64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// Writes a cache: the header placeholder first, then (optionally) matrix rows streamed by the caller,
/// then words and table by [`Builder::finish`], which rewrites the header.
pub struct Builder<W: Write + Seek> {
    out: W,
    pos: u64,
    offsets: Vec<u64>,
    blob: Vec<u8>,
}

impl<W: Write + Seek> Builder<W> {
    pub fn new(mut out: W) -> std::io::Result<Self> {
        out.write_all(&[0u8; HEADER_LEN])?;
        Ok(Self { out, pos: HEADER_LEN as u64, offsets: vec![0], blob: Vec::new() })
    }

    /// Appends matrix values (only for an inline matrix, which starts at [`HEADER_LEN`]).
    pub fn push_values(&mut self, values: &[f32]) -> std::io::Result<()> {
        let mut buf = Vec::with_capacity(values.len() * 4);
        for v in values {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        self.out.write_all(&buf)?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    pub fn push_word(&mut self, word: &[u8]) {
        self.blob.extend_from_slice(word);
        self.offsets.push(self.blob.len() as u64);
    }

    pub fn n_words(&self) -> usize {
        self.offsets.len() - 1
    }

    fn pad_to_8(&mut self) -> std::io::Result<()> {
        let pad = (8 - self.pos % 8) % 8;
        self.out.write_all(&[0u8; 8][..pad as usize])?;
        self.pos += pad;
        Ok(())
    }

    /// Writes offsets, words and the hash table, then the header (with the section offsets and the
    /// duplicate count filled in). Returns the writer and the final header.
    pub fn finish(mut self, mut header: Header) -> std::io::Result<(W, Header)> {
        self.pad_to_8()?;
        header.n_words = self.n_words() as u64;
        header.offsets_offset = self.pos;
        let mut buf: Vec<u8> = self.offsets.iter().flat_map(|o| o.to_le_bytes()).collect();
        self.out.write_all(&buf)?;
        self.pos += buf.len() as u64;
        header.blob_offset = self.pos;
        header.blob_len = self.blob.len() as u64;
        self.out.write_all(&self.blob)?;
        self.pos += self.blob.len() as u64;
        self.pad_to_8()?;
        let (table, duplicates) = self.table();
        header.table_offset = self.pos;
        header.table_slots = table.len() as u64;
        header.duplicates = duplicates;
        buf = table.iter().flat_map(|s| s.to_le_bytes()).collect();
        self.out.write_all(&buf)?;
        self.out.seek(SeekFrom::Start(0))?;
        self.out.write_all(MAGIC)?;
        for s in header.slots() {
            self.out.write_all(&s.to_le_bytes())?;
        }
        self.out.flush()?;
        Ok((self.out, header))
    }

    fn word(&self, i: usize) -> &[u8] {
        &self.blob[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    fn table(&self) -> (Vec<u32>, u64) {
        let n = self.n_words();
        let slots = (2 * n + 2).next_power_of_two();
        let mask = slots - 1;
        let mut table = vec![0u32; slots];
        let mut duplicates = 0;
        for i in 0..n {
            let w = self.word(i);
            let mut s = fnv64(w) as usize & mask;
            loop {
                match table[s] {
                    0 => {
                        table[s] = i as u32 + 1;
                        break;
                    }
                    k if self.word(k as usize - 1) == w => {
                        duplicates += 1;
                        if duplicates <= 5 {
                            tracing::warn!(
                                "duplicate word '{}': keeping its first row",
                                String::from_utf8_lossy(w)
                            );
                        }
                        break;
                    }
                    _ => s = (s + 1) & mask,
                }
            }
        }
        (table, duplicates)
    }
}

/// Read access to a finished cache held in memory or mapped.
pub struct View<'a> {
    pub bytes: &'a [u8],
    pub header: Header,
}

impl View<'_> {
    pub fn word(&self, i: usize) -> &[u8] {
        let off = |k: usize| {
            let at = self.header.offsets_offset as usize + 8 * k;
            u64::from_le_bytes(self.bytes[at..at + 8].try_into().expect("8 bytes")) as usize
        };
        let blob = &self.bytes[self.header.blob_offset as usize..][..self.header.blob_len as usize];
        blob.get(off(i)..off(i + 1)).unwrap_or(&[])
    }

    /// The row of `word`, if it is in the vocabulary.
    pub fn find(&self, word: &[u8]) -> Option<usize> {
        let mask = self.header.table_slots as usize - 1;
        let table = &self.bytes[self.header.table_offset as usize..];
        let mut s = fnv64(word) as usize & mask;
        for _ in 0..=mask {
            let k = u32::from_le_bytes(table[4 * s..4 * s + 4].try_into().expect("4 bytes")) as usize;
            if k == 0 || k > self.header.n_words as usize {
                return None;
            }
            if self.word(k - 1) == word {
                return Some(k - 1);
            }
            s = (s + 1) & mask;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_duplicates() {
        let mut b = Builder::new(std::io::Cursor::new(Vec::new())).unwrap();
        for (w, v) in [("a", 1.0f32), ("bb", 2.0), ("a", 3.0), ("日本", 4.0)] {
            b.push_word(w.as_bytes());
            b.push_values(&[v, -v]).unwrap();
        }
        let header = Header { dim: 2, matrix_offset: HEADER_LEN as u64, matrix_rows: 4, ..Header::default() };
        let (cursor, header) = b.finish(header).unwrap();
        let bytes = cursor.into_inner();
        assert_eq!(Header::read(&bytes), Some(header));
        assert_eq!(header.duplicates, 1);
        let view = View { bytes: &bytes, header };
        assert_eq!(view.find(b"a"), Some(0));
        assert_eq!(view.find("日本".as_bytes()), Some(3));
        assert_eq!(view.find(b"c"), None);
        assert_eq!(view.word(1), b"bb");
        assert!(Header::read(&bytes[..bytes.len() - 1]).is_none(), "a truncated cache is rejected");
    }

    /// A corrupted cache whose counts overflow is rejected, not a panic.
    #[test]
    fn overflowing_counts_are_rejected() {
        let mut b = Builder::new(std::io::Cursor::new(Vec::new())).unwrap();
        b.push_word(b"a");
        b.push_values(&[1.0]).unwrap();
        let header = Header { dim: 1, matrix_offset: HEADER_LEN as u64, matrix_rows: 1, ..Header::default() };
        let mut bytes = b.finish(header).unwrap().0.into_inner();
        for field in [4, 5] {
            let mut bad = bytes.clone();
            bad[8 + 8 * field..16 + 8 * field].copy_from_slice(&u64::MAX.to_le_bytes());
            assert!(Header::read(&bad).is_none(), "field {field}");
        }
        bytes.truncate(HEADER_LEN - 1);
        assert!(Header::read(&bytes).is_none());
    }
}
