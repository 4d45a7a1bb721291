//! Word vectors against gensim (golden/fasttext_oov.npz, MANIFEST-2 §2) and the other fixture formats.

use std::path::Path;
use text::vectors::fasttext;
use text::{CachePolicy, VectorFormat, Vectors};

struct Golden {
    npz: fileio::Npz,
    meta: serde_json::Value,
}

impl Golden {
    fn load() -> Option<Self> {
        let npz = fileio::Npz::open(&fileio::fixture("golden/fasttext_oov.npz")?).unwrap();
        let meta = std::fs::read_to_string(fileio::fixture("golden/fasttext_oov.meta.json")?).unwrap();
        Some(Golden { npz, meta: serde_json::from_str(&meta).unwrap() })
    }
    fn f64s(&mut self, name: &str) -> fileio::Array<f64> {
        self.npz.array::<f64>(name).unwrap()
    }
    fn scalar(&mut self, name: &str) -> f64 {
        self.f64s(name).scalar()
    }
    fn strings(&self, key: &str) -> Vec<String> {
        self.meta[key].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect()
    }
}

fn open(path: &Path, dir: &Path) -> Vectors {
    Vectors::open(path, &CachePolicy::Dir(dir.to_path_buf())).unwrap()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fasttext_bin_header_matches_gensim() {
    let Some(mut g) = Golden::load() else { return };
    let bytes = std::fs::read(fileio::fixture("vectors/gensim_lee_fasttext.bin").unwrap()).unwrap();
    let m = fasttext::read(&bytes).unwrap();
    assert!(!m.new_format);
    assert_eq!(g.scalar("is_new_format"), 0.0);
    let a = m.args;
    let ints = [
        ("dim", a.dim),
        ("ws", a.ws),
        ("epoch", a.epoch),
        ("min_count", a.min_count),
        ("neg", a.neg),
        ("word_ngrams", a.word_ngrams),
        ("loss", a.loss),
        ("model", a.model),
        ("bucket", a.bucket),
        ("minn", a.minn),
        ("maxn", a.maxn),
        ("lr_update_rate", a.lr_update_rate),
        ("nwords", m.nwords as i32),
        ("vocab_size", m.words.len() as i32),
        ("file_int32_0", a.dim),
        ("file_int32_1", a.ws),
    ];
    for (name, value) in ints {
        assert_eq!(g.scalar(name), f64::from(value), "{name}");
    }
    assert_eq!(g.scalar("ntokens"), m.ntokens as f64);
    assert_eq!(g.scalar("t"), a.t);
    let counts = g.f64s("vocab_counts").data;
    assert_eq!(counts, m.counts.iter().map(|&c| c as f64).collect::<Vec<_>>());
    let vocab = g.strings("vocab");
    let words: Vec<&str> = m.words.iter().map(|&(s, e)| std::str::from_utf8(&bytes[s..e]).unwrap()).collect();
    assert_eq!(words, vocab);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fasttext_words_ngrams_and_vectors_match_gensim() {
    let Some(mut g) = Golden::load() else { return };
    let dir = tempfile::tempdir().unwrap();
    let v = open(&fileio::fixture("vectors/gensim_lee_fasttext.bin").unwrap(), dir.path());
    assert_eq!((v.format(), v.dim(), v.len()), (VectorFormat::FastTextBin, 10, 1762));
    let s = v.subwords().unwrap();
    let (hashes, buckets, counts) = (g.f64s("ngram_hash"), g.f64s("ngram_bucket"), g.f64s("ngram_count"));
    let (index, expected) = (g.f64s("word_index"), g.f64s("vec_gensim"));
    let grams_meta = g.meta["ngrams"].clone();
    for (k, word) in g.strings("words").iter().enumerate() {
        let grams = fasttext::ngrams(word, s.minn, s.maxn);
        let n = grams.len();
        assert_eq!(n as f64, counts.data[k], "{word}");
        let names: Vec<String> = grams.iter().map(|b| String::from_utf8(b.clone()).unwrap()).collect();
        let golden_names: Vec<&str> =
            grams_meta[k].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
        assert_eq!(names, golden_names, "{word}");
        let row_h = hashes.row(k);
        let row_b = buckets.row(k);
        for (j, gram) in grams.iter().enumerate() {
            assert_eq!(f64::from(fasttext::hash(gram)), row_h[j], "{word} n-gram {j}");
        }
        assert!(row_h[n..].iter().all(|&x| x == 0.0) && row_b[n..].iter().all(|&x| x == -1.0));
        let got_b: Vec<f64> = v.ngram_buckets(word).iter().map(|&b| b as f64).collect();
        assert_eq!(got_b, &row_b[..n], "{word}");
        assert_eq!(v.index_of(word).map_or(-1.0, |i| i as f64), index.data[k], "{word}");
        let vec = v.get(word).or_else(|| v.subword_vector(word)).unwrap();
        for (a, b) in vec.iter().zip(expected.row(k)) {
            assert!((f64::from(*a) - b).abs() <= 1e-6, "{word}: {a} vs {b}");
        }
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fasttext_input_matrix_is_bitwise_and_the_cache_is_reused() {
    let Some(mut g) = Golden::load() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = fileio::fixture("vectors/gensim_lee_fasttext.bin").unwrap();
    let v = open(&path, dir.path());
    let m = g.f64s("input_matrix");
    assert_eq!(m.shape, [2762, 10]);
    for i in 0..m.rows() {
        let bits: Vec<u32> = v.row(i).unwrap().iter().map(|x| x.to_bits()).collect();
        let want: Vec<u32> = m.row(i).iter().map(|&x| (x as f32).to_bits()).collect();
        assert_eq!(bits, want, "row {i}");
    }
    let cache = v.cache_path().unwrap().to_path_buf();
    assert!(cache.starts_with(dir.path()));
    let again = open(&path, dir.path());
    assert_eq!(again.cache_path(), Some(cache.as_path()));
    assert_eq!(again.get("speech"), v.get("speech"));
}

/// The same model rewritten in fastText's current layout (magic, version 12, prune index -1, a
/// quantisation flag before each matrix) gives the same vectors.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fasttext_new_layout_reads_the_same() {
    let Some(path) = fileio::fixture("vectors/gensim_lee_fasttext.bin") else { return };
    let old = std::fs::read(&path).unwrap();
    let m = fasttext::read(&old).unwrap();
    let dict_end = m.words.last().unwrap().1 + 1 + 8 + 1;
    let mut new = Vec::new();
    new.extend(fasttext::MAGIC.to_le_bytes());
    new.extend(12i32.to_le_bytes());
    new.extend(&old[..56 + 20]); // args (12 × i32 + f64), dictionary counts and ntokens
    new.extend((-1i64).to_le_bytes());
    new.extend(&old[56 + 20..dict_end]);
    new.push(0);
    let output_start = m.matrix_offset + m.matrix_rows * 10 * 4;
    new.extend(&old[dict_end..output_start]);
    new.push(0);
    new.extend(&old[output_start..]);
    let parsed = fasttext::read(&new).unwrap();
    assert!(parsed.new_format && parsed.version == Some(12));
    assert_eq!((parsed.args, parsed.counts.len()), (m.args, m.counts.len()));

    let dir = tempfile::tempdir().unwrap();
    let new_path = dir.path().join("new.bin");
    std::fs::write(&new_path, &new).unwrap();
    let (a, b) = (open(&path, dir.path()), open(&new_path, dir.path()));
    for word in ["the", "Governor-General", "naïve", "xyzzyq"] {
        assert_eq!(a.get(word).or(a.subword_vector(word)), b.get(word).or(b.subword_vector(word)), "{word}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn vec_text_parses_like_gensim() {
    let Some(mut g) = Golden::load() else { return };
    let dir = tempfile::tempdir().unwrap();
    let v = open(&fileio::fixture("vectors/gensim_lee_fasttext.vec").unwrap(), dir.path());
    assert_eq!((v.format(), v.len(), v.dim()), (VectorFormat::Text, 1762, 10));
    assert_eq!(g.f64s("vec_header").data, [1762.0, 10.0]);
    let rows = g.f64s("vec_text_f32");
    for (k, word) in g.strings("vec_words").iter().enumerate() {
        let got: Vec<u32> = v.get(word).unwrap().iter().map(|x| x.to_bits()).collect();
        let want: Vec<u32> = rows.row(k).iter().map(|&x| (x as f32).to_bits()).collect();
        assert_eq!(got, want, "{word}");
    }
    assert!(v.subwords().is_none() && v.subword_vector("xyzzyq").is_none());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn glove_and_word2vec_text_and_binary() {
    let Some(glove) = fileio::fixture("vectors/gensim_test_glove.txt") else { return };
    let dir = tempfile::tempdir().unwrap();
    let v = open(&glove, dir.path());
    // 76 rows (MANIFEST.md says 75 words; `wc -l` and the distinct first columns say 76).
    assert_eq!((v.format(), v.len(), v.dim()), (VectorFormat::Glove, 76, 50));
    assert_eq!(&v.get("the").unwrap()[..3], [0.418, 0.24968, -0.41242]);

    let w2v = fileio::fixture("vectors/gensim_EN.1-10.cbow1_wind5_hs0_neg10_size300_smpl1e-05.txt").unwrap();
    let t = open(&w2v, dir.path());
    assert_eq!((t.format(), t.len(), t.dim()), (VectorFormat::Text, 20, 300));
    assert_eq!(t.word(0), "one");
    assert_eq!(t.get("one").unwrap()[0], "-1.671300083398818970e-02".parse::<f64>().unwrap() as f32);

    // The same vectors written as word2vec binary.
    let mut bin = format!("{} {}\n", t.len(), t.dim()).into_bytes();
    for i in 0..t.len() {
        bin.extend(t.word(i).as_bytes());
        bin.push(b' ');
        bin.extend(t.row(i).unwrap().iter().flat_map(|x| x.to_le_bytes()));
        bin.push(b'\n');
    }
    let bin_path = dir.path().join("w2v.bin");
    std::fs::write(&bin_path, bin).unwrap();
    let b = open(&bin_path, dir.path());
    assert_eq!((b.format(), b.len()), (VectorFormat::Word2VecBinary, 20));
    for i in 0..t.len() {
        assert_eq!(b.get(&t.word(i)), t.row(i));
    }
}

#[test]
fn a_changed_source_is_indexed_again() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.vec");
    std::fs::write(&path, "2 2\na 1 2\nb 3 4\n").unwrap();
    let v = Vectors::open(&path, &CachePolicy::Beside).unwrap();
    let cache = v.cache_path().unwrap().to_path_buf();
    assert_eq!(cache, dir.path().join("small.vec.ohgcache"));
    assert_eq!(v.get("b"), Some(vec![3.0, 4.0]));
    drop(v);
    std::fs::write(&path, "2 2\na 1 2\nb 5 6.5\nc 0 0\n").unwrap();
    let v = Vectors::open(&path, &CachePolicy::Beside).unwrap();
    assert_eq!((v.get("b"), v.len()), (Some(vec![5.0, 6.5]), 3));
    std::fs::write(&cache, b"OHGVEC\0\x01 broken").unwrap();
    let v = Vectors::open(&path, &CachePolicy::Beside).unwrap();
    assert_eq!(v.get("c"), Some(vec![0.0, 0.0]), "a broken cache is rebuilt");
    std::fs::write(&path, "2 2\na 1 2\nb 1 x\n").unwrap();
    let err = Vectors::open(&path, &CachePolicy::Memory).unwrap_err().to_string();
    assert!(err.contains("small.vec:3:") && err.contains("'x' is not a number"), "{err}");
}
