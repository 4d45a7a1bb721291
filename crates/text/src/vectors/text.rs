//! Vector files in text form (fastText `.vec`, word2vec text: a `count dim` header line; GloVe: no
//! header) and word2vec binary (`count dim` line, then `word ` + dim little-endian f32 per word),
//! streamed into a cache [`Builder`]. Text values are parsed as f64 and rounded to f32, as gensim's
//! `load_word2vec_format` does. Text files are parsed in parallel, in chunks of lines.

use super::cache::Builder;
use crate::ParseError;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::io::{Seek, Write};

const CHUNK_BYTES: usize = 4 << 20;

/// The error type of a build: the file is malformed, or the cache could not be written.
#[derive(Debug)]
pub enum BuildError {
    Parse(ParseError),
    Io(std::io::Error),
}

impl From<std::io::Error> for BuildError {
    fn from(e: std::io::Error) -> Self {
        BuildError::Io(e)
    }
}

impl From<ParseError> for BuildError {
    fn from(e: ParseError) -> Self {
        BuildError::Parse(e)
    }
}

/// The `count dim` header of word2vec/fastText files, and where the body starts.
pub fn header(src: &[u8]) -> Option<(usize, usize, usize)> {
    let end = src.iter().take(64).position(|&b| b == b'\n')?;
    let line = std::str::from_utf8(&src[..end]).ok()?;
    let mut f = line.split_ascii_whitespace().map(|x| x.parse::<usize>().ok());
    match (f.next(), f.next(), f.next()) {
        (Some(Some(n)), Some(Some(dim)), None) if dim > 0 => Some((n, dim, end + 1)),
        _ => None,
    }
}

/// True when a file with a `count dim` header continues in binary (word2vec `binary=True`).
pub fn is_binary_after_header(src: &[u8], dim: usize, body: usize) -> bool {
    let rest = &src[body..];
    let Some(space) = rest.iter().take(1024).position(|&b| b == b' ') else { return false };
    let probe = &rest[space + 1..][..dim.saturating_mul(4).min(64).min(rest.len() - space - 1)];
    !probe.iter().all(|&b| b.is_ascii_graphic() || b == b' ' || b == b'\n' || b == b'\r' || b == b'\t')
}

struct Chunk {
    words: Vec<(usize, usize)>,
    values: Vec<f32>,
    lines: usize,
}

/// Parses a text vector file into `builder`; returns `dim`. With a header its count is checked (a
/// mismatch is a warning); without one (GloVe) the first line sets `dim`.
pub fn build_text<W: Write + Seek>(
    src: &[u8],
    builder: &mut Builder<W>,
    progress: &ProgressBar,
) -> Result<usize, BuildError> {
    let (declared, dim, body_start, mut line_base) = match header(src) {
        Some((n, dim, body)) => (Some(n), fitting_dim(dim, 2, src.len())?, body, 1),
        None => {
            let first = src.split(|&b| b == b'\n').next().unwrap_or(&[]);
            let fields = first.split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty()).count();
            if fields < 2 {
                return Err(
                    ParseError::new(1, "expected `count dim` or `word v1 v2 ...` on the first line").into()
                );
            }
            (None, fields - 1, 0, 0)
        }
    };
    let body = &src[body_start..];
    let batch = rayon::current_num_threads() * 2;
    let mut pos = 0;
    while pos < body.len() {
        let mut ranges = Vec::with_capacity(batch);
        while ranges.len() < batch && pos < body.len() {
            let mut end = (pos + CHUNK_BYTES).min(body.len());
            end += body[end..].iter().position(|&b| b == b'\n').map_or(body.len() - end, |p| p + 1);
            ranges.push(pos..end);
            pos = end;
        }
        let parsed: Vec<_> = ranges.par_iter().map(|r| parse_chunk(&body[r.clone()], dim)).collect();
        for (chunk, range) in parsed.into_iter().zip(&ranges) {
            let chunk = chunk.map_err(|e| ParseError::new(line_base + e.line, e.message))?;
            builder.push_values(&chunk.values)?;
            for (s, e) in chunk.words {
                builder.push_word(&body[range.start + s..range.start + e]);
            }
            line_base += chunk.lines;
        }
        progress.set_position((body_start + pos) as u64);
    }
    if let Some(n) = declared.filter(|&n| n != builder.n_words()) {
        tracing::warn!("the header declares {n} words, the file has {}", builder.n_words());
    }
    Ok(dim)
}

fn parse_chunk(chunk: &[u8], dim: usize) -> Result<Chunk, ParseError> {
    let mut out = Chunk { words: Vec::new(), values: Vec::with_capacity(chunk.len() / 8), lines: 0 };
    let mut start = 0;
    for line in chunk.split_inclusive(|&b| b == b'\n') {
        out.lines += 1;
        let n = out.lines;
        let text = line.trim_ascii_end();
        let here = start;
        start += line.len();
        if text.is_empty() {
            continue;
        }
        let word_end = text.iter().position(|&b| b == b' ' || b == b'\t').unwrap_or(text.len());
        let before = out.values.len();
        for field in text[word_end..].split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty()) {
            let v = std::str::from_utf8(field).ok().and_then(|s| s.parse::<f64>().ok());
            let v = v.ok_or_else(|| {
                ParseError::new(n, format!("'{}' is not a number", String::from_utf8_lossy(field)))
            })?;
            out.values.push(v as f32);
        }
        let found = out.values.len() - before;
        if found != dim {
            return Err(ParseError::new(n, format!("expected {dim} values after the word, found {found}")));
        }
        out.words.push((here, here + word_end));
    }
    Ok(out)
}

/// `dim` from a header, refused when one vector of it, at `bytes_per_value` or more each, is larger
/// than the whole file: a header cannot make the index claim more than the file holds.
fn fitting_dim(dim: usize, bytes_per_value: usize, file_len: usize) -> Result<usize, ParseError> {
    match dim.checked_mul(bytes_per_value) {
        Some(bytes) if bytes <= file_len => Ok(dim),
        _ => Err(ParseError::new(
            1,
            format!("vectors of {dim} values do not fit in the file ({file_len} bytes)"),
        )),
    }
}

/// Parses a word2vec binary file into `builder`; returns `dim`.
pub fn build_word2vec_binary<W: Write + Seek>(
    src: &[u8],
    builder: &mut Builder<W>,
) -> Result<usize, BuildError> {
    let (n, dim, mut pos) = header(src).ok_or_else(|| ParseError::new(1, "expected a `count dim` header"))?;
    let width = fitting_dim(dim, 4, src.len())? * 4;
    let mut values = vec![0f32; dim];
    for i in 0..n {
        while pos < src.len() && src[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let len = src[pos..].iter().position(|&b| b == b' ');
        let len =
            len.ok_or_else(|| ParseError::new(0, format!("word {i} of {n}: the file ends inside it")))?;
        let word = &src[pos..pos + len];
        pos += len + 1;
        let raw = src.get(pos..pos + width);
        let raw = raw
            .ok_or_else(|| ParseError::new(0, format!("word {i} of {n}: the file ends inside its vector")))?;
        for (v, b) in values.iter_mut().zip(raw.chunks_exact(4)) {
            *v = f32::from_le_bytes(b.try_into().expect("4 bytes"));
        }
        builder.push_word(word);
        builder.push_values(&values)?;
        pos += width;
    }
    Ok(dim)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(src: &[u8]) -> Result<(usize, usize, Vec<u8>), BuildError> {
        let mut b = Builder::new(std::io::Cursor::new(Vec::new()))?;
        let dim = build_text(src, &mut b, &ProgressBar::hidden())?;
        let n = b.n_words();
        Ok((dim, n, b.finish(Default::default())?.0.into_inner()))
    }

    #[test]
    fn headers_and_glove() {
        assert_eq!(header(b"1762 10\nthe"), Some((1762, 10, 8)));
        assert_eq!(header(b"the 0.1 0.2\n"), None);
        let (dim, n, _) = build(b"the 0.5 -1\r\nof 2 3\n").unwrap();
        assert_eq!((dim, n), (2, 2));
        let (dim, n, _) = build(b"2 3\na 1 2 3 \nb 4 5 6 \n").unwrap();
        assert_eq!((dim, n), (3, 2));
    }

    #[test]
    fn bad_rows_name_their_line() {
        let Err(BuildError::Parse(e)) = build(b"2 2\na 1 2\nb 1 x\n") else {
            panic!("expected a parse error")
        };
        assert_eq!((e.line, e.message.as_str()), (3, "'x' is not a number"));
        let Err(BuildError::Parse(e)) = build(b"a 1 2\nb 1\n") else { panic!("expected a parse error") };
        assert_eq!(e.line, 2);
    }

    #[test]
    fn a_word2vec_header_with_a_huge_dim_is_an_error() {
        let mut b = Builder::new(std::io::Cursor::new(Vec::new())).unwrap();
        let Err(BuildError::Parse(e)) = build_word2vec_binary(b"1 4611686018427387904\nab \x00", &mut b)
        else {
            panic!("expected a parse error")
        };
        assert!(e.message.contains("do not fit in the file"), "{}", e.message);
    }

    /// Found by fuzzing: a text header whose `dim` overflows the index's byte counts was accepted
    /// with no rows, and the index built from it was then refused as corrupt (a panic).
    #[test]
    fn a_text_header_with_a_huge_dim_is_an_error() {
        let Err(BuildError::Parse(e)) = build(b"3 0004950301410315410315\n") else {
            panic!("expected a parse error")
        };
        assert_eq!(e.line, 1);
        assert!(e.message.contains("do not fit in the file (25 bytes)"), "{}", e.message);
        assert!(build(b"1 3\na 1 2 3\n").is_ok(), "a dim that fits stays accepted");
    }

    #[test]
    fn binary_detection() {
        let mut bin = b"1 2\nab ".to_vec();
        bin.extend(1.5f32.to_le_bytes());
        bin.extend((-2.0f32).to_le_bytes());
        assert!(is_binary_after_header(&bin, 2, 4));
        assert!(!is_binary_after_header(b"1 2\nab 1.5 -2\n", 2, 4));
        let mut b = Builder::new(std::io::Cursor::new(Vec::new())).unwrap();
        assert_eq!(build_word2vec_binary(&bin, &mut b).unwrap(), 2);
        assert_eq!(b.n_words(), 1);
        assert!(build_word2vec_binary(&bin[..bin.len() - 1], &mut b).is_err());
    }
}
