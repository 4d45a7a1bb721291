//! Word vectors: fastText `.vec` / `.bin`, word2vec text / binary, GloVe text.
//!
//! Opening a file the first time indexes it into a cache (see [`cache`] for the layout), by default
//! `<file>.ohgcache` beside it; when that folder is not writable, in `$OHGESTURE_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/ohgesture`, else `~/.cache/ohgesture`. The cache records the source's size and
//! modification time, so a changed source is indexed again; it is written atomically. Later opens
//! map it into memory and touch nothing else: loading takes milliseconds whatever the file's size.
//! A fastText `.bin` cache holds only the dictionary index; its matrix is read from the `.bin` itself
//! (mapped), so the 7 GB crawl model is not copied.
//!
//! Memory maps assume the files are not modified in place while open (atomic replacement is fine).

pub mod cache;
pub mod fasttext;
mod text;

use crate::error::io_error;
use crate::{Error, Result};
use cache::{Builder, Header, View};
use memmap2::Mmap;
use serde::Serialize;
use std::path::{Path, PathBuf};
use text::BuildError;

/// The vector file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum VectorFormat {
    /// `count dim` header, then `word v1 .. vdim` lines (fastText `.vec`, word2vec `binary=False`).
    Text,
    /// Lines of `word v1 .. vdim` without a header.
    Glove,
    /// word2vec `binary=True`.
    Word2VecBinary,
    /// fastText's binary model, with subword n-grams.
    FastTextBin,
}

impl VectorFormat {
    fn code(self) -> u64 {
        self as u64 + 1
    }

    /// Detects the format from the file's first bytes.
    pub fn detect(src: &[u8]) -> Self {
        match text::header(src) {
            Some((_, dim, body)) if text::is_binary_after_header(src, dim, body) => {
                VectorFormat::Word2VecBinary
            }
            Some(_) => VectorFormat::Text,
            None if fasttext::looks_like_bin(src) => VectorFormat::FastTextBin,
            None => VectorFormat::Glove,
        }
    }
}

/// Where the index cache goes.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum CachePolicy {
    /// `<file>.ohgcache` beside the file, else the user cache folder (see the module docs).
    #[default]
    Beside,
    /// In this folder.
    Dir(PathBuf),
    /// Index in memory only, write nothing.
    Memory,
}

/// fastText subword parameters: n-grams of `minn..=maxn` characters hashed into `bucket` rows that
/// follow the `nwords` word rows of the input matrix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Subwords {
    pub minn: usize,
    pub maxn: usize,
    pub bucket: usize,
    pub nwords: usize,
}

enum Store {
    Map(Mmap),
    Owned(Vec<u8>),
}

impl std::ops::Deref for Store {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Store::Map(m) => m,
            Store::Owned(v) => v,
        }
    }
}

/// An opened vector file.
pub struct Vectors {
    format: VectorFormat,
    cache: Store,
    header: Header,
    /// The source file, mapped, where the matrix lives in it (fastText `.bin`).
    source: Option<Mmap>,
    cache_path: Option<PathBuf>,
}

impl std::fmt::Debug for Vectors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vectors").field("format", &self.format).field("header", &self.header).finish()
    }
}

fn map(path: &Path) -> Result<Mmap> {
    let file = std::fs::File::open(path).map_err(io_error(path))?;
    // SAFETY: the files are read-only inputs; the crate documents that they must not be modified in
    // place while open (caches are only ever replaced by an atomic rename).
    unsafe { Mmap::map(&file) }.map_err(io_error(path))
}

fn source_stamp(path: &Path) -> Result<(u64, u64)> {
    let meta = std::fs::metadata(path).map_err(io_error(path))?;
    let mtime = meta.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok());
    Ok((meta.len(), mtime.map_or(0, |d| d.as_nanos() as u64)))
}

fn user_cache_dir() -> Option<PathBuf> {
    let env = |k| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    env("OHGESTURE_CACHE_DIR")
        .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("ohgesture")))
        .or_else(|| env("HOME").map(|d| d.join(".cache").join("ohgesture")))
}

/// A cache file name inside a shared folder: the source's name plus a hash of its full path.
fn cache_name_in(dir: &Path, path: &Path) -> PathBuf {
    let full = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let name = path.file_name().map_or_else(|| "vectors".into(), |n| n.to_string_lossy().into_owned());
    dir.join(format!("{name}.{:016x}.ohgcache", cache::fnv64(full.as_os_str().as_encoded_bytes())))
}

/// Where a cache for `path` may be, in the order they are tried.
fn cache_candidates(path: &Path, policy: &CachePolicy) -> Vec<PathBuf> {
    match policy {
        CachePolicy::Beside => {
            let mut beside = path.as_os_str().to_owned();
            beside.push(".ohgcache");
            let mut c = vec![PathBuf::from(beside)];
            c.extend(user_cache_dir().map(|d| cache_name_in(&d, path)));
            c
        }
        CachePolicy::Dir(d) => vec![cache_name_in(d, path)],
        CachePolicy::Memory => Vec::new(),
    }
}

impl Vectors {
    /// Opens a vector file (format detected from its content), through its cache.
    pub fn open(path: &Path, policy: &CachePolicy) -> Result<Self> {
        let stamp = source_stamp(path)?;
        let candidates = cache_candidates(path, policy);
        for c in candidates.iter().filter(|c| c.is_file()) {
            match Self::from_cache(path, c, stamp) {
                Ok(Some(v)) => {
                    tracing::debug!("{}: using the cache {}", path.display(), c.display());
                    return Ok(v);
                }
                Ok(None) => tracing::info!("{}: stale or foreign cache, indexing again", c.display()),
                Err(e) => tracing::warn!("{e}; indexing again"),
            }
        }
        let source = map(path)?;
        if source.is_empty() {
            return Err(Error::Invalid { path: path.into(), message: "the vector file is empty".into() });
        }
        let format = VectorFormat::detect(&source);
        tracing::info!("{}: indexing {format:?} vectors (once; later runs use the cache)", path.display());
        for c in &candidates {
            match Self::build_file(path, c, &source, format, stamp) {
                Ok(()) => {
                    if let Some(v) = Self::from_cache(path, c, stamp)? {
                        return Ok(v);
                    }
                }
                Err(BuildError::Parse(e)) => return Err(e.at(path)),
                Err(BuildError::Io(e)) => tracing::warn!("cannot write the cache {}: {e}", c.display()),
            }
        }
        let bytes = build(&source, format, stamp, std::io::Cursor::new(Vec::new()))
            .map_err(|e| match e {
                BuildError::Parse(e) => e.at(path),
                BuildError::Io(source) => Error::Io { path: path.into(), source },
            })?
            .into_inner();
        let header = Header::read(&bytes).ok_or_else(|| Error::Invalid {
            path: path.into(),
            message: "the index built from it is inconsistent (a bug in ohgesture: please report it)".into(),
        })?;
        let source = header.matrix_in_source.then_some(source);
        Ok(Vectors { format, cache: Store::Owned(bytes), header, source, cache_path: None })
    }

    fn build_file(
        path: &Path,
        cache_path: &Path,
        source: &[u8],
        format: VectorFormat,
        stamp: (u64, u64),
    ) -> std::result::Result<(), BuildError> {
        if let Some(dir) = cache_path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let mut parse_error = None;
        let written = fileio::write_atomic_with(cache_path, |w| match build(source, format, stamp, w) {
            Ok(_) => Ok(()),
            Err(BuildError::Io(e)) => Err(e),
            Err(BuildError::Parse(e)) => {
                parse_error = Some(e);
                Err(std::io::Error::other("malformed vector file"))
            }
        });
        match (parse_error, written) {
            (Some(e), _) => Err(BuildError::Parse(e)),
            (None, Err(fileio::Error::Io { source, .. })) => Err(BuildError::Io(source)),
            (None, Err(e)) => Err(BuildError::Io(std::io::Error::other(e.to_string()))),
            (None, Ok(())) => {
                tracing::info!("{}: indexed into {}", path.display(), cache_path.display());
                Ok(())
            }
        }
    }

    /// Opens a cache if it is valid and made from the source as it is now.
    fn from_cache(path: &Path, cache_path: &Path, stamp: (u64, u64)) -> Result<Option<Self>> {
        let bytes = map(cache_path)?;
        let Some(header) = Header::read(&bytes) else { return Ok(None) };
        if (header.source_len, header.source_mtime_ns) != stamp {
            return Ok(None);
        }
        let Some(format) = [
            VectorFormat::Text,
            VectorFormat::Glove,
            VectorFormat::Word2VecBinary,
            VectorFormat::FastTextBin,
        ]
        .into_iter()
        .find(|f| f.code() == header.format) else {
            return Ok(None);
        };
        let source = if header.matrix_in_source {
            let src = map(path)?;
            let end = header.matrix_offset + header.matrix_rows * header.dim * 4;
            if (src.len() as u64) < end {
                return Ok(None);
            }
            Some(src)
        } else {
            None
        };
        Ok(Some(Vectors {
            format,
            cache: Store::Map(bytes),
            header,
            source,
            cache_path: Some(cache_path.into()),
        }))
    }

    fn view(&self) -> View<'_> {
        View { bytes: &self.cache, header: self.header }
    }

    pub fn format(&self) -> VectorFormat {
        self.format
    }

    pub fn dim(&self) -> usize {
        self.header.dim as usize
    }

    /// Number of word rows (duplicates included; see [`Vectors::duplicates`]).
    pub fn len(&self) -> usize {
        self.header.n_words as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Words that appeared again later in the file; lookups return their first row.
    pub fn duplicates(&self) -> usize {
        self.header.duplicates as usize
    }

    /// The cache file in use (`None` when indexed in memory).
    pub fn cache_path(&self) -> Option<&Path> {
        self.cache_path.as_deref()
    }

    /// The dictionary row of `word`, exactly as spelled (case-sensitive).
    pub fn index_of(&self, word: &str) -> Option<usize> {
        self.view().find(word.as_bytes())
    }

    /// The word of row `i` (lossy UTF-8).
    pub fn word(&self, i: usize) -> String {
        String::from_utf8_lossy(self.view().word(i)).into_owned()
    }

    /// Row `i` of the stored matrix as written in the file (`None` past its end): for a `.bin` the
    /// input matrix, whose rows after the words are the n-gram buckets.
    pub fn row(&self, i: usize) -> Option<Vec<f32>> {
        (i < self.header.matrix_rows as usize).then(|| self.row_in_range(i))
    }

    /// Row `i`, which the caller knows to exist (a dictionary or bucket row; the header was checked).
    fn row_in_range(&self, i: usize) -> Vec<f32> {
        let dim = self.dim();
        let bytes: &[u8] = match &self.source {
            Some(src) => src,
            None => &self.cache,
        };
        let start = self.header.matrix_offset as usize + i * dim * 4;
        bytes[start..start + dim * 4]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect()
    }

    /// The subword parameters of a fastText `.bin` (`None` for other formats).
    pub fn subwords(&self) -> Option<Subwords> {
        (self.format == VectorFormat::FastTextBin && self.header.bucket > 0).then_some(Subwords {
            minn: self.header.minn as usize,
            maxn: self.header.maxn as usize,
            bucket: self.header.bucket as usize,
            nwords: self.len(),
        })
    }

    /// The n-gram bucket indices of `word` (empty without subwords).
    pub fn ngram_buckets(&self, word: &str) -> Vec<usize> {
        self.subwords().map_or_else(Vec::new, |s| fasttext::ngram_buckets(word, s.minn, s.maxn, s.bucket))
    }

    /// The vector of an in-vocabulary word (exact spelling), or `None`. For a fastText `.bin` this is
    /// gensim's `wv[word]`: the word row plus its n-gram rows, summed in f32 in n-gram order, divided
    /// by 1 + the number of n-grams. For the other formats, the row as stored.
    pub fn get(&self, word: &str) -> Option<Vec<f32>> {
        let i = self.index_of(word)?;
        let v = self.row_in_range(i);
        Some(match self.subwords() {
            Some(s) => {
                self.mean_with_ngrams(Some(v), &fasttext::ngram_buckets(word, s.minn, s.maxn, s.bucket))
            }
            None => v,
        })
    }

    /// fastText's vector for a word out of the vocabulary: the mean of its n-gram rows in f32 (zeros
    /// when it has none), as gensim computes it. `None` without subword information.
    pub fn subword_vector(&self, word: &str) -> Option<Vec<f32>> {
        let s = self.subwords()?;
        Some(self.mean_with_ngrams(None, &fasttext::ngram_buckets(word, s.minn, s.maxn, s.bucket)))
    }

    fn mean_with_ngrams(&self, word_row: Option<Vec<f32>>, buckets: &[usize]) -> Vec<f32> {
        let nwords = self.len();
        let n = buckets.len() + usize::from(word_row.is_some());
        let mut v = word_row.unwrap_or_else(|| vec![0.0; self.dim()]);
        for &b in buckets {
            for (x, y) in v.iter_mut().zip(self.row_in_range(nwords + b)) {
                *x += y;
            }
        }
        if n > 0 {
            let d = n as f32;
            v.iter_mut().for_each(|x| *x /= d);
        }
        v
    }
}

/// Indexes `source` into `out` (a file or memory).
fn build<W: std::io::Write + std::io::Seek>(
    source: &[u8],
    format: VectorFormat,
    (source_len, source_mtime_ns): (u64, u64),
    out: W,
) -> std::result::Result<W, BuildError> {
    let mut builder = Builder::new(out)?;
    let mut header = Header { source_len, source_mtime_ns, format: format.code(), ..Header::default() };
    let progress = indicatif::ProgressBar::new(source.len() as u64);
    match format {
        VectorFormat::Text | VectorFormat::Glove => {
            header.dim = text::build_text(source, &mut builder, &progress)? as u64;
            header.matrix_offset = cache::HEADER_LEN as u64;
            header.matrix_rows = builder.n_words() as u64;
        }
        VectorFormat::Word2VecBinary => {
            header.dim = text::build_word2vec_binary(source, &mut builder)? as u64;
            header.matrix_offset = cache::HEADER_LEN as u64;
            header.matrix_rows = builder.n_words() as u64;
        }
        VectorFormat::FastTextBin => {
            let model = fasttext::read(source)?;
            for &(s, e) in &model.words {
                builder.push_word(&source[s..e]);
            }
            let a = model.args;
            header.dim = a.dim as u64;
            header.matrix_in_source = true;
            header.matrix_offset = model.matrix_offset as u64;
            header.matrix_rows = model.matrix_rows as u64;
            (header.minn, header.maxn, header.bucket) = (a.minn as u64, a.maxn as u64, a.bucket as u64);
        }
    }
    progress.finish_and_clear();
    Ok(builder.finish(header)?.0)
}
