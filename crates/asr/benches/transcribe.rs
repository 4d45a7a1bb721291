//! The work of one 30 s window at openai's Whisper sizes, with random weights of the real shapes: the
//! encoder, 100 text tokens decoded one at a time through the cache (about 75 words, brisk speech), and
//! the word-timing pass over the whole sequence. Prints the real-time factor (seconds per second of
//! speech). Use the machine's cores (RAYON_NUM_THREADS=2 here).
//!
//! `cargo bench -p asr --bench transcribe -- --warm-up-time 1 --measurement-time 5`
//! (`ASR_SIZES=tiny,base,small` picks the sizes; default tiny and base.)

use asr::mel::LogMel;
use asr::model::Whisper;
use asr::WhisperConfig;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Instant;

const TOKENS: usize = 100;
const WINDOW_S: f64 = 30.0;

/// Encoder, decoding and alignment of one window.
fn window(model: &Whisper, mel: &LogMel) {
    let audio = model.encode(mel).unwrap();
    let mut state = model.start(&audio);
    let prompt = [50258, 50259, 50360, 50364];
    model.decode(&mut state, &prompt, &[]).unwrap();
    let text: Vec<u32> = (0..TOKENS as u32).map(|i| 300 + 7 * i).collect();
    for &t in &text {
        black_box(model.decode(&mut state, &[t], &[]).unwrap());
    }
    let sequence: Vec<u32> = prompt.iter().chain(&text).copied().chain([50257]).collect();
    let heads: Vec<[usize; 2]> =
        (0..model.config.decoder_attention_heads).map(|h| [model.config.decoder_layers - 1, h]).collect();
    black_box(model.decode(&mut model.start(&audio), &sequence, &heads).unwrap());
}

fn bench(c: &mut Criterion) {
    let sizes = std::env::var("ASR_SIZES").unwrap_or_else(|_| "tiny,base".into());
    let samples: Vec<f32> =
        (0..480_000).map(|i| 0.1 * ((i as f32) * 0.031).sin() * ((i as f32) * 0.0003).cos()).collect();
    let mel = LogMel::new(&samples, 80, 0).window(0, 3000, 3000);
    let mut group = c.benchmark_group("whisper_window_30s");
    group.sample_size(10);
    for size in sizes.split(',') {
        let config = WhisperConfig::size(size).unwrap_or_else(|| panic!("no Whisper size {size}"));
        let model = Whisper::random(config, 1).unwrap();
        window(&model, &mel);
        let start = Instant::now();
        window(&model, &mel);
        let per = start.elapsed().as_secs_f64();
        let encode = Instant::now();
        black_box(model.encode(&mel).unwrap());
        eprintln!(
            "whisper-{size}: {per:.2} s per 30 s window (encoder {:.2} s) = real-time factor {:.3}, {} rayon threads",
            encode.elapsed().as_secs_f64(),
            per / WINDOW_S,
            rayon::current_num_threads()
        );
        group.bench_function(size, |b| b.iter(|| window(&model, &mel)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
