//! fastText's binary model (`.bin`): header, dictionary and the location of the input matrix, in the
//! old layout (no magic; the file starts with `dim`, `ws`, ...) and the new one (magic 793712314,
//! version 12, a prune index and a quantisation flag). Subword n-grams and their hash follow gensim
//! 4.4 (`compute_ngrams_bytes`, `ft_hash_bytes`), see golden MANIFEST-2 §2.

use crate::ParseError;

pub const MAGIC: i32 = 793_712_314;

/// The model arguments stored at the start of a `.bin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Args {
    pub dim: i32,
    pub ws: i32,
    pub epoch: i32,
    pub min_count: i32,
    pub neg: i32,
    pub word_ngrams: i32,
    pub loss: i32,
    pub model: i32,
    pub bucket: i32,
    pub minn: i32,
    pub maxn: i32,
    pub lr_update_rate: i32,
    pub t: f64,
}

/// What the vector code needs from a `.bin`: arguments, words, and where the input matrix
/// (`nwords + bucket` rows of `dim` little-endian f32) starts.
#[derive(Debug, Clone, PartialEq)]
pub struct BinModel {
    pub new_format: bool,
    pub version: Option<i32>,
    pub args: Args,
    pub nwords: usize,
    pub ntokens: i64,
    /// Byte ranges of the words in the file, in dictionary order.
    pub words: Vec<(usize, usize)>,
    pub counts: Vec<i64>,
    pub matrix_offset: usize,
    pub matrix_rows: usize,
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8], ParseError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end =
            end.ok_or_else(|| ParseError::new(0, format!("file ends at byte {} inside {what}", self.pos)))?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn i32(&mut self, what: &str) -> Result<i32, ParseError> {
        Ok(i32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    fn i64(&mut self, what: &str) -> Result<i64, ParseError> {
        Ok(i64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn f64(&mut self, what: &str) -> Result<f64, ParseError> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
}

/// True when the first 8 bytes look like a fastText `.bin` (either layout).
pub fn looks_like_bin(bytes: &[u8]) -> bool {
    let Some(head) = bytes.get(..8) else { return false };
    let a = i32::from_le_bytes(head[..4].try_into().expect("4 bytes"));
    let b = i32::from_le_bytes(head[4..].try_into().expect("4 bytes"));
    a == MAGIC || ((1..=100_000).contains(&a) && (1..=10_000).contains(&b))
}

/// Parses header, dictionary and matrix header of a `.bin` held in memory (a memory map).
pub fn read(bytes: &[u8]) -> Result<BinModel, ParseError> {
    let mut r = Reader { bytes, pos: 0 };
    let first = r.i32("the header")?;
    let (new_format, version, dim, ws) = if first == MAGIC {
        let version = r.i32("the version")?;
        (true, Some(version), r.i32("dim")?, r.i32("ws")?)
    } else {
        (false, None, first, r.i32("ws")?)
    };
    let mut next = |what| r.i32(what);
    let (epoch, min_count, neg, word_ngrams) =
        (next("epoch")?, next("minCount")?, next("neg")?, next("wordNgrams")?);
    let (loss, model, bucket, minn) = (next("loss")?, next("model")?, next("bucket")?, next("minn")?);
    let (maxn, lr_update_rate) = (next("maxn")?, next("lrUpdateRate")?);
    let t = r.f64("t")?;
    let args = Args {
        dim,
        ws,
        epoch,
        min_count,
        neg,
        word_ngrams,
        loss,
        model,
        bucket,
        minn,
        maxn,
        lr_update_rate,
        t,
    };
    if dim <= 0 || bucket < 0 || minn < 0 || maxn < 0 {
        return Err(ParseError::new(0, format!("implausible fastText arguments {args:?}")));
    }
    let (size, nwords, nlabels) = (r.i32("the dictionary size")?, r.i32("nwords")?, r.i32("nlabels")?);
    if nlabels > 0 {
        return Err(ParseError::new(
            0,
            "a supervised fastText model (with labels) has no word vectors to use",
        ));
    }
    if size != nwords || size < 0 {
        return Err(ParseError::new(0, format!("dictionary size {size} differs from nwords {nwords}")));
    }
    let ntokens = r.i64("ntokens")?;
    let prune = if new_format { r.i64("pruneidx_size")? } else { 0 };
    // Each entry takes at least a NUL, a count and a type byte: the header's size alone never
    // decides an allocation.
    let room = (bytes.len() - r.pos) / 10;
    let mut words = Vec::with_capacity((size as usize).min(room));
    let mut counts = Vec::with_capacity((size as usize).min(room));
    for i in 0..size as usize {
        let start = r.pos;
        let len = bytes[start..].iter().position(|&b| b == 0);
        let len =
            len.ok_or_else(|| ParseError::new(0, format!("word {i} is not terminated by a NUL byte")))?;
        r.pos = start + len + 1;
        words.push((start, start + len));
        counts.push(r.i64("a word count")?);
        r.take(1, "a word type")?;
    }
    if prune > 0 {
        return Err(ParseError::new(0, "pruned (quantised) fastText models are not supported"));
    }
    if new_format && r.take(1, "the quantisation flag")?[0] != 0 {
        return Err(ParseError::new(0, "quantised fastText models (.ftz) are not supported"));
    }
    let (rows, cols) = (r.i64("the matrix rows")?, r.i64("the matrix columns")?);
    let expected_rows = i64::from(nwords) + i64::from(bucket);
    if cols != i64::from(dim) || rows != expected_rows {
        return Err(ParseError::new(
            0,
            format!("input matrix is {rows}×{cols}, expected {expected_rows}×{dim}"),
        ));
    }
    let matrix_offset = r.pos;
    let matrix_bytes = (rows as usize).checked_mul(cols as usize).and_then(|n| n.checked_mul(4));
    let matrix_bytes = matrix_bytes
        .ok_or_else(|| ParseError::new(0, format!("an input matrix of {rows}×{cols} is beyond any file")))?;
    r.take(matrix_bytes, "the input matrix")?;
    let matrix_rows = rows as usize;
    Ok(BinModel {
        new_format,
        version,
        args,
        nwords: nwords as usize,
        ntokens,
        words,
        counts,
        matrix_offset,
        matrix_rows,
    })
}

/// The character n-grams of `"<" + word + ">"` as gensim's `compute_ngrams_bytes` makes them: for each
/// start at a UTF-8 lead byte, lengths `minn..=maxn` in characters, skipping the lone `<` and `>`.
pub fn ngrams(word: &str, minn: usize, maxn: usize) -> Vec<Vec<u8>> {
    let wrapped = format!("<{word}>");
    let b = wrapped.as_bytes();
    let mut out = Vec::new();
    for i in 0..b.len() {
        if b[i] & 0xC0 == 0x80 {
            continue;
        }
        let (mut j, mut n) = (i, 0);
        while j < b.len() && n < maxn {
            j += 1;
            while j < b.len() && b[j] & 0xC0 == 0x80 {
                j += 1;
            }
            n += 1;
            if n >= minn && !(n == 1 && (i == 0 || j == b.len())) {
                out.push(b[i..j].to_vec());
            }
        }
    }
    out
}

/// fastText's 32-bit FNV-1a with its signed-char quirk: each byte is sign-extended before the XOR.
pub fn hash(bytes: &[u8]) -> u32 {
    bytes.iter().fold(2_166_136_261u32, |h, &b| (h ^ (b as i8 as i32 as u32)).wrapping_mul(16_777_619))
}

/// The bucket index (`hash % bucket`, 0-based among the bucket rows) of each n-gram of `word`.
pub fn ngram_buckets(word: &str, minn: usize, maxn: usize, bucket: usize) -> Vec<usize> {
    if bucket == 0 {
        return Vec::new();
    }
    ngrams(word, minn, maxn).iter().map(|g| hash(g) as usize % bucket).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ngrams_follow_gensim() {
        let grams: Vec<String> =
            ngrams("日本", 3, 6).into_iter().map(|g| String::from_utf8(g).unwrap()).collect();
        assert_eq!(grams, ["<日本", "<日本>", "日本>"]);
        assert_eq!(ngrams("q", 3, 6), [b"<q>".to_vec()]);
        assert_eq!(ngrams("ab", 1, 2).len(), 5, "a, b, <a, ab, b> (lone < and > skipped)");
    }

    #[test]
    fn hash_sign_extends_bytes() {
        assert_eq!(hash(b""), 2_166_136_261);
        // For ASCII the quirk changes nothing: FNV-1a of "a" is 0xe40c292c.
        assert_eq!(hash(b"a"), 0xe40c_292c);
        // 0xC3 sign-extends to 0xFFFFFFC3, so the high bits flip, unlike plain FNV-1a (0x...).
        assert_ne!(hash(&[0xC3]), (2_166_136_261u32 ^ 0xC3).wrapping_mul(16_777_619));
    }

    #[test]
    fn truncated_files_are_errors() {
        let mut bin = Vec::new();
        for v in [10, 5, 5, 5, 5, 1, 2, 2, 10, 3, 6, 100] {
            bin.extend(i32::to_le_bytes(v));
        }
        bin.extend(1e-4f64.to_le_bytes());
        assert!(looks_like_bin(&bin));
        assert!(read(&bin).unwrap_err().message.contains("dictionary size"));
        assert!(!looks_like_bin(b"1762 10\nthe 0.1"));
    }

    /// The old-format header of a model with `dim`, `bucket`, and a dictionary of `size` words.
    fn header(dim: i32, bucket: i32, size: i32) -> Vec<u8> {
        let mut bin = Vec::new();
        for v in [dim, 5, 5, 5, 5, 1, 2, 2, bucket, 3, 6, 100] {
            bin.extend(i32::to_le_bytes(v));
        }
        bin.extend(1e-4f64.to_le_bytes());
        for v in [size, size, 0] {
            bin.extend(i32::to_le_bytes(v));
        }
        bin.extend(0i64.to_le_bytes());
        bin
    }

    /// Header counts never decide an allocation or overflow: a 2³¹-word dictionary in a few bytes,
    /// and a matrix whose byte size overflows, are errors.
    #[test]
    fn huge_header_counts_are_errors() {
        let err = read(&header(300, 2_000_000, i32::MAX)).unwrap_err();
        assert!(err.message.contains("word 0 is not terminated"), "{}", err.message);
        let mut bin = header(i32::MAX, i32::MAX, 1);
        bin.extend(b"a\0");
        bin.extend(1i64.to_le_bytes());
        bin.push(0);
        bin.extend((i64::from(i32::MAX) + 1).to_le_bytes());
        bin.extend(i64::from(i32::MAX).to_le_bytes());
        let err = read(&bin).unwrap_err();
        assert!(
            err.message.contains("inside the input matrix") || err.message.contains("beyond any file"),
            "{}",
            err.message
        );
    }
}
