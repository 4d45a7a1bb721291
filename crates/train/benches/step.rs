//! One training step (forward tape, backward, AdamW) at the published DSG configuration (latent 256,
//! 8 layers, 88 frames, audio 1024) at batch 32, and at a small configuration at batch 8.
//! Throughput: samples per second = batch / step time; FLOPs ≈ 3 × `Weights::flops(frames)` per sample.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use model::{ModelConfig, Variant, Weights};
use train::{backward, huber_loss, params, AdamW, AdamWConfig, Batch, Scratch, SplitMix, Tape};

fn values(rng: &mut SplitMix, n: usize) -> Vec<f32> {
    (0..n).map(|_| (rng.unit() * 2.0 - 1.0) as f32).collect()
}

fn bench_config(c: &mut Criterion, name: &str, config: ModelConfig, batch: usize) {
    let n = config.network.clone();
    let mut weights = Weights::init(config.clone(), 0);
    let mut rng = SplitMix::new(1, 0, 0);
    let f = n.frames;
    let x_t = values(&mut rng, batch * f * n.features);
    let x0 = values(&mut rng, batch * f * n.features);
    let seed = values(&mut rng, batch * n.features * n.seed_frames);
    let mut style = vec![0.0; batch * config.styles()];
    (0..batch).for_each(|s| style[s * config.styles() + s % config.styles()] = 1.0);
    let audio = values(&mut rng, batch * f * config.audio.dim);
    let text = config.variant.has_text().then(|| values(&mut rng, batch * f * config.text.dim));
    let t: Vec<usize> = (0..batch).map(|s| (s * 37) % 1000).collect();
    let keep = vec![true; batch];
    let b = Batch {
        batch,
        x_t: &x_t,
        t: &t,
        seed: &seed,
        style: &style,
        audio: &audio,
        text: text.as_deref(),
        keep_style: &keep,
        keep_seed: &keep,
    };
    let (mut tape, mut scratch, mut grads) =
        (Tape::default(), Scratch::default(), params::zeros_like(&weights));
    let mut optimizer = AdamW::new(&weights);
    let adamw = AdamWConfig { lr: 3e-5, betas: [0.9, 0.999], eps: 1e-8, weight_decay: 0.0 };
    let mut d_out = vec![0.0; x0.len()];
    let gflop = 3.0 * weights.flops(f) * batch as f64 / 1e9;
    eprintln!("{name}: {gflop:.1} GFLOP per step (3 × forward)");
    let mut group = c.benchmark_group("train_step");
    group.sample_size(10).throughput(Throughput::Elements(batch as u64));
    group.bench_function(name, |bench| {
        bench.iter(|| {
            let out = tape.forward(&weights, &b);
            huber_loss(out, &x0, batch, &mut d_out);
            backward(&weights, &b, &tape, &d_out, &mut grads, &mut scratch);
            optimizer.update(&adamw, &mut weights, &mut grads);
        })
    });
    group.finish();
}

fn steps(c: &mut Criterion) {
    bench_config(c, "dsg_published_b32", ModelConfig::published(Variant::Dsg), 32);
    let mut small = ModelConfig::published(Variant::Ohgesture);
    let n = &mut small.network;
    (n.latent, n.layers, n.ff, n.heads, n.local_heads, n.style_latent, n.audio_latent) =
        (64, 2, 128, 4, 4, 16, 32);
    (small.audio.dim, small.text.dim) = (57, 300);
    bench_config(c, "ohgesture_small_b8", small, 8);
}

criterion_group!(benches, steps);
criterion_main!(benches);
