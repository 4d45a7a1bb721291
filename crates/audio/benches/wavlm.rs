//! WavLM-Large with random weights of the real shape on one 4.4 s window (70 400 samples → 219 frames):
//! seconds of audio per second and GFLOP/s. Use the machine's cores (RAYON_NUM_THREADS=2 here).
//!
//! `RAYON_NUM_THREADS=2 cargo bench -p audio --bench wavlm -- --warm-up-time 1 --measurement-time 3`

use audio::wavlm::{WavLm, WavLmConfig};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Instant;

fn bench(c: &mut Criterion) {
    let model = WavLm::random(WavLmConfig::large(), 1).unwrap();
    let wav: Vec<f32> =
        (0..70_400).map(|i| 0.1 * ((i as f32) * 0.031).sin() + 0.05 * ((i as f32) * 0.0071).cos()).collect();
    let flops = model.flops(wav.len());
    let _ = model.forward(&wav, false).unwrap();
    let runs = 3;
    let start = Instant::now();
    for _ in 0..runs {
        black_box(model.forward(black_box(&wav), false).unwrap());
    }
    let per = start.elapsed().as_secs_f64() / runs as f64;
    eprintln!(
        "WavLM-Large 4.4 s window: {:.3} s per window = {:.2} s of audio per second, {:.1} GFLOP/s ({:.1} GFLOP), {} rayon threads",
        per,
        4.4 / per,
        flops / per / 1e9,
        flops / 1e9,
        rayon::current_num_threads()
    );
    let mut group = c.benchmark_group("wavlm_large");
    group.sample_size(10);
    group.bench_function("forward_4p4s", |b| {
        b.iter(|| black_box(model.forward(black_box(&wav), false).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
