//! The acoustic encoder on one core: seconds of audio per second (× real time).
//!
//! `cargo bench -p audio --bench acoustic -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Instant;

/// 30 s of a speech-like test signal at 16 kHz: a gliding harmonic tone gated at 4 Hz, plus noise.
fn signal() -> Vec<f32> {
    let mut noise = 12345u32;
    (0..16_000 * 30)
        .map(|i| {
            let t = i as f32 / 16_000.0;
            let f0 = 140.0 + 40.0 * (0.5 * t).sin();
            let gate = if (t * 4.0).fract() < 0.6 { 1.0 } else { 0.05 };
            noise = noise.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let n = (noise >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
            gate * (0.3 * (std::f32::consts::TAU * f0 * t).sin()
                + 0.1 * (std::f32::consts::TAU * 2.0 * f0 * t).sin())
                + 0.01 * n
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let y = signal();
    let seconds = y.len() as f64 / 16_000.0;
    let mut enc = audio::acoustic::AcousticEncoder::new(16_000, 20.0).unwrap();
    let start = Instant::now();
    let frames = enc.encode(&y);
    let once = start.elapsed().as_secs_f64();
    eprintln!(
        "acoustic: {} frames × {}, one pass {:.1} ms = {:.0}× real time (1 thread)",
        frames.rows,
        frames.cols,
        once * 1e3,
        seconds / once
    );
    let mut group = c.benchmark_group("acoustic");
    group.sample_size(10).throughput(Throughput::Elements(y.len() as u64));
    group.bench_function("encode_30s_16k_20fps", |b| b.iter(|| black_box(enc.encode(black_box(&y)))));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
