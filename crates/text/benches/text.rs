//! Vector loading (first, indexing; later, from the cache) on a generated 200k × 300 `.vec`, and
//! alignment throughput in frames per second.
//!
//! `cargo bench -p text --bench text -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use text::{AlignOptions, CachePolicy, Lookup, Oov, Vectors, Word};

const WORDS: usize = 200_000;
const DIM: usize = 300;

/// A crawl-like `.vec`: header, then `word v1 .. v300` with 4 decimals, from a fixed LCG.
fn generate(dir: &Path) -> PathBuf {
    let path = dir.join("big.vec");
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    writeln!(out, "{WORDS} {DIM}").unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for i in 0..WORDS {
        write!(out, "w{i}").unwrap();
        for _ in 0..DIM {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let v = ((state >> 40) as f64 / (1u64 << 24) as f64 - 0.5) * 0.4;
            write!(out, " {v:.4}").unwrap();
        }
        writeln!(out).unwrap();
    }
    out.flush().unwrap();
    path
}

fn cache_of(path: &Path) -> PathBuf {
    let mut c = path.as_os_str().to_owned();
    c.push(".ohgcache");
    PathBuf::from(c)
}

fn loading(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let path = generate(dir.path());
    let mb = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
    eprintln!("generated {} ({mb:.0} MB)", path.display());
    let mut group = c.benchmark_group("vec_200k_x_300");
    group.sample_size(10).sampling_mode(SamplingMode::Flat);
    group.bench_function("first_load_indexing", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let _ = std::fs::remove_file(cache_of(&path));
                let t = Instant::now();
                let v = Vectors::open(&path, &CachePolicy::Beside).unwrap();
                total += t.elapsed();
                assert!(v.cache_path().is_some());
            }
            total
        })
    });
    group.sampling_mode(SamplingMode::Auto);
    Vectors::open(&path, &CachePolicy::Beside).unwrap();
    group.bench_function("cached_load", |b| {
        b.iter(|| Vectors::open(&path, &CachePolicy::Beside).unwrap().get("w199999").unwrap()[0])
    });
    group.finish();

    let vectors = Vectors::open(&path, &CachePolicy::Beside).unwrap();
    // A 10-minute take at 20 fps with ~2.5 words per second, each word 0.3 s, some unknown.
    let words: Vec<Word> = (0..1500)
        .map(|i| Word {
            start_s: i as f64 * 0.4,
            end_s: i as f64 * 0.4 + 0.3,
            label: if i % 10 == 0 { format!("unknown{i}") } else { format!("W{}", i * 97 % WORDS) },
            line: 0,
        })
        .collect();
    let options = AlignOptions { fps: 20.0, n_frames: 12_000, oov: Oov::Zeros, lookup: Lookup::Fallback };
    let mut group = c.benchmark_group("align");
    group.throughput(Throughput::Elements(options.n_frames as u64));
    group.bench_function("10min_take_300d_frames", |b| {
        b.iter(|| text::align(&words, &vectors, &options).unwrap().frames_with_text)
    });
    group.finish();
}

criterion_group!(benches, loading);
criterion_main!(benches);
