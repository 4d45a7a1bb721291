//! One forward pass of the denoiser at 88 frames, batch 1 and 2 (the guidance pair), for the DSG
//! (attention over time) and compat (per-token) variants. Throughput is reported in elements/s where one
//! element is one FLOP, so "Gelem/s" reads as GFLOP/s.
//!
//! Weights are pseudo-random with the published shapes (no fixtures needed).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use model::checkpoint::keys;
use model::{Denoiser, Inputs, ModelConfig, Tensor, TensorMap, Variant, View, Weights, Workspace};
use std::hint::black_box;

/// Deterministic values in [−scale, scale).
fn values(n: usize, seed: u64, scale: f32) -> Vec<f32> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
        })
        .collect()
}

fn network(variant: Variant) -> Denoiser {
    let config = ModelConfig::published(variant);
    let map: TensorMap = keys::expected(&config)
        .into_iter()
        .enumerate()
        .map(|(i, (k, shape))| {
            let n = shape.iter().product();
            (k, Tensor::new(shape, values(n, i as u64, 0.05)))
        })
        .collect();
    Denoiser::new(Weights::from_tensors(map, config, "bench").unwrap())
}

fn bench(c: &mut Criterion) {
    let frames = 88;
    for variant in [Variant::Dsg, Variant::OhgestureCompat] {
        let net = network(variant);
        let cfg = net.weights.config.clone();
        let flops = net.weights.flops(frames);
        let mut group = c.benchmark_group(format!("forward_{variant}"));
        for batch in [1usize, 2] {
            let x = values(batch * cfg.network.features * frames, 1, 1.0);
            let seed = values(batch * cfg.network.features * cfg.network.seed_frames, 2, 1.0);
            let style = vec![1.0 / cfg.styles() as f32; batch * cfg.styles()];
            let audio = values(batch * frames * cfg.audio.dim, 3, 1.0);
            let text = variant.has_text().then(|| values(batch * frames * cfg.text.dim, 4, 0.3));
            let t: Vec<i64> = (0..batch as i64).map(|b| 500 + b).collect();
            let (features, seed_frames) = (cfg.network.features, cfg.network.seed_frames);
            let inputs = Inputs {
                x: View::new("x", &x, [batch, features, 1, frames]).unwrap(),
                t: View::new("t", &t, [batch]).unwrap(),
                seed: View::new("seed", &seed, [batch, features, 1, seed_frames]).unwrap(),
                style: View::new("style", &style, [batch, cfg.styles()]).unwrap(),
                audio: View::new("audio", &audio, [batch, frames, cfg.audio.dim]).unwrap(),
                text: text.as_deref().map(|t| View::new("text", t, [batch, frames, cfg.text.dim]).unwrap()),
                mask_local: None,
            };
            let uncond: Vec<bool> = (0..batch).map(|b| b == 1).collect();
            let mut ws = Workspace::default();
            let mut out = vec![0.0; x.len()];
            group.throughput(Throughput::Elements((flops * batch as f64) as u64));
            group.bench_function(format!("batch{batch}_frames{frames}"), |b| {
                b.iter(|| net.forward(black_box(&inputs), &uncond, &mut ws, &mut out).unwrap())
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
