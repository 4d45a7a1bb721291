//! Words to frames: OHGesture's `word2vec.py` (L101-133): `emb = zeros(n_frames, dim)`, then for each
//! word in order `emb[int(start·fps) : int(end·fps)] = vector`, so a later word overwrites an earlier
//! one where they overlap, silence stays zero, and spans past the end are cut off.

use crate::{normalise, spread, Error, Result, Vectors, Word};
use serde::Serialize;

/// What an out-of-vocabulary word gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Oov {
    /// Zeros, as OHGesture did.
    #[default]
    Zeros,
    /// fastText's n-gram vector (needs a `.bin`).
    Subword,
}

/// How a transcript word is looked up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lookup {
    /// `word.lower()` only, exactly OHGesture's `word2vec.py`.
    Lower,
    /// `word.lower()` first; when that is not in the vocabulary, the [`normalise`]d words (a
    /// contraction expanded into two words shares the span by character length).
    #[default]
    Fallback,
    /// Always the [`normalise`]d words.
    Normalised,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignOptions {
    /// Frames per second of the motion (20 for OHGesture).
    pub fps: f64,
    /// Number of frames, from the audio: `len(wav_16k)·fps // 16000` in OHGesture.
    pub n_frames: usize,
    pub oov: Oov,
    pub lookup: Lookup,
}

/// `n_frames × dim` vectors, row-major f32, and what happened on the way.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aligned {
    pub n_frames: usize,
    pub dim: usize,
    #[serde(skip)]
    pub data: Vec<f32>,
    /// Looked-up words (after normalisation) that were not in the vocabulary, in order.
    pub oov_words: Vec<String>,
    /// Words placed (after normalisation).
    pub words: usize,
    /// Frames that hold a word (the rest is silence, zero).
    pub frames_with_text: usize,
}

/// Places each word's vector on its frames. Words are taken in the given order (sorted by start for
/// a [`crate::Transcript`]), later ones overwriting earlier ones.
pub fn align(words: &[Word], vectors: &Vectors, options: &AlignOptions) -> Result<Aligned> {
    if options.oov == Oov::Subword && vectors.subwords().is_none() {
        return Err(Error::Options(format!(
            "subword vectors for unknown words need a fastText .bin with n-gram buckets, not {:?} vectors",
            vectors.format()
        )));
    }
    if !(options.fps.is_finite() && options.fps > 0.0) {
        return Err(Error::Options(format!("fps must be a positive number, not {}", options.fps)));
    }
    let (n, dim) = (options.n_frames, vectors.dim());
    let mut out = Aligned {
        n_frames: n,
        dim,
        data: vec![0.0; n * dim],
        oov_words: Vec::new(),
        words: 0,
        frames_with_text: 0,
    };
    let mut filled = vec![false; n];
    for word in words {
        for (start_s, end_s, vector) in resolve(word, vectors, options, &mut out.oov_words) {
            out.words += 1;
            let frame = |t: f64| ((t * options.fps) as i64).clamp(0, n as i64) as usize;
            let (first, end) = (frame(start_s), frame(end_s).max(frame(start_s)));
            let rows = out.data[first * dim..end * dim].chunks_exact_mut(dim);
            for (row, flag) in rows.zip(&mut filled[first..end]) {
                row.copy_from_slice(&vector);
                *flag = true;
            }
        }
    }
    out.frames_with_text = filled.iter().filter(|&&f| f).count();
    if !out.oov_words.is_empty() {
        tracing::info!("{} word(s) not in the vocabulary (got {:?})", out.oov_words.len(), options.oov);
    }
    Ok(out)
}

/// The spans and vectors one transcript word becomes (several after a contraction is expanded, none
/// for a label that is only punctuation).
fn resolve(
    word: &Word,
    vectors: &Vectors,
    options: &AlignOptions,
    oov: &mut Vec<String>,
) -> Vec<(f64, f64, Vec<f32>)> {
    let lower = word.label.to_lowercase();
    if options.lookup != Lookup::Normalised {
        if let Some(v) = vectors.get(&lower) {
            return vec![(word.start_s, word.end_s, v)];
        }
    }
    let tokens = if options.lookup == Lookup::Lower { vec![lower] } else { normalise(&word.label) };
    let parts = match tokens.len() {
        1 => vec![Word { label: tokens[0].clone(), ..word.clone() }],
        _ => spread(word.start_s, word.end_s, &tokens, word.line),
    };
    parts
        .into_iter()
        .map(|p| {
            let v = vectors.get(&p.label).unwrap_or_else(|| {
                oov.push(p.label.clone());
                match options.oov {
                    Oov::Subword => {
                        vectors.subword_vector(&p.label).unwrap_or_else(|| vec![0.0; vectors.dim()])
                    }
                    Oov::Zeros => vec![0.0; vectors.dim()],
                }
            });
            (p.start_s, p.end_s, v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CachePolicy;

    fn vectors(dir: &std::path::Path) -> Vectors {
        let path = dir.join("v.vec");
        std::fs::write(&path, "4 2\nhello 1 2\nworld 3 4\ndo 5 6\nnot 7 8\n").unwrap();
        Vectors::open(&path, &CachePolicy::Memory).unwrap()
    }

    fn word(s: f64, e: f64, l: &str) -> Word {
        Word { start_s: s, end_s: e, label: l.into(), line: 0 }
    }

    fn opts(n_frames: usize, lookup: Lookup) -> AlignOptions {
        AlignOptions { fps: 20.0, n_frames, oov: Oov::Zeros, lookup }
    }

    #[test]
    fn frames_follow_int_start_times_fps_and_later_words_win() {
        let dir = tempfile::tempdir().unwrap();
        let v = vectors(dir.path());
        // hello: int(0.06·20)=1 .. int(0.26·20)=5; world: 4 .. 7 overwrites frame 4; past the end is cut.
        let words = [word(0.06, 0.26, "Hello"), word(0.2, 0.35, "world"), word(0.4, 9.0, "hello")];
        let a = align(&words, &v, &opts(9, Lookup::Lower)).unwrap();
        let frames: Vec<f32> = a.data.chunks(2).map(|r| r[0]).collect();
        assert_eq!(frames, [0.0, 1.0, 1.0, 1.0, 3.0, 3.0, 3.0, 0.0, 1.0]);
        assert_eq!((a.frames_with_text, a.words), (7, 3));
    }

    #[test]
    fn lookup_modes_and_oov() {
        let dir = tempfile::tempdir().unwrap();
        let v = vectors(dir.path());
        let words = [word(0.0, 0.5, "don't"), word(0.5, 1.0, "World!")];
        let lower = align(&words, &v, &opts(20, Lookup::Lower)).unwrap();
        assert_eq!(lower.oov_words, ["don't", "world!"]);
        assert!(lower.data.iter().all(|&x| x == 0.0));
        let fallback = align(&words, &v, &opts(20, Lookup::Fallback)).unwrap();
        assert!(fallback.oov_words.is_empty());
        // "do not" splits 0..0.5 s by characters: do 0..0.2 s (frames 0..4), not 0.2..0.5 s (4..10).
        assert_eq!((fallback.data[0], fallback.data[3 * 2], fallback.data[4 * 2]), (5.0, 5.0, 7.0));
        assert_eq!(fallback.data[10 * 2], 3.0);
        let mut o = opts(20, Lookup::Fallback);
        o.oov = Oov::Subword;
        assert!(matches!(align(&words, &v, &o), Err(Error::Options(_))));
    }
}
