//! Word vectors for the lexicon in fastText text format (`.vec`): a `count dim` header line, then one
//! word and its `dim` values per line. Content and function words form two clusters (a shared offset
//! on the first axis) around per-word random directions, so the vectors carry a little structure.

use crate::lexicon;
use crate::rng::Rng;
use std::fmt::Write;

/// Default dimension of the corpus's word vectors.
pub const DEFAULT_DIM: usize = 16;

/// The `.vec` text for every lexicon word, `dim` values each, deterministic in `seed`.
pub fn vec_text(seed: u64, dim: usize) -> String {
    let words: Vec<&lexicon::Entry> = lexicon::all_words().collect();
    let mut out = format!("{} {dim}\n", words.len());
    for (i, entry) in words.iter().enumerate() {
        let mut rng = Rng::new(seed ^ 0x5EC7_0125, i as u64);
        let cluster = if entry.stress.is_some() { 0.5 } else { -0.5 };
        out.push_str(entry.word);
        for d in 0..dim {
            let v = 0.3 * rng.normal() + if d == 0 { cluster } else { 0.0 };
            let _ = write!(out, " {v:.5}");
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_crate_reads_every_word() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("vectors.vec");
        std::fs::write(&path, vec_text(4, 8)).unwrap();
        let v = text::Vectors::open(&path, &text::CachePolicy::Memory).unwrap();
        assert_eq!((v.len(), v.dim()), (lexicon::all_words().count(), 8));
        for e in lexicon::all_words() {
            let row = v.row(v.index_of(e.word).unwrap()).unwrap();
            assert_eq!(row.len(), 8);
            assert!(row.iter().all(|x| x.is_finite()));
        }
        assert_eq!(vec_text(4, 8), vec_text(4, 8));
        assert_ne!(vec_text(4, 8), vec_text(5, 8));
    }
}
