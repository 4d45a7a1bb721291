//! Fuzzes the word-vector readers (fastText `.bin`, word2vec/GloVe/fastText text), indexed in memory,
//! and the lookups (in-vocabulary and subword) that follow.
#![no_main]

use libfuzzer_sys::fuzz_target;
use text::{CachePolicy, Vectors};

fuzz_target!(|data: &[u8]| {
    for name in ["v.bin", "v.vec"] {
        let path = ohgesture_fuzz::scratch(name, data);
        let Ok(vectors) = Vectors::open(&path, &CachePolicy::Memory) else { continue };
        for word in ["the", "gesture", "ohgesture-unseen"] {
            if let Some(v) = vectors.get(word) {
                assert_eq!(v.len(), vectors.dim());
            }
        }
        if !vectors.is_empty() {
            let _ = vectors.row(0);
            let _ = vectors.word(0);
        }
    }
});
