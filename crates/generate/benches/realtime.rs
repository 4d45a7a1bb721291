//! Real-time factor of generation, denoiser only (no audio encoder, no BVH decoding): one 4 s window
//! (80 new frames at 20 fps) on the peers' random-init DSG weights, which have the published shapes.
//! Needs OHGESTURE_FIXTURES; prints a skip message otherwise.
//!
//! `cargo bench -p generate --bench realtime` reports seconds per 4 s of speech; the real-time factor is
//! that time / 4 s. DDPM-1000 runs only with `OHGESTURE_BENCH_DDPM=1` (about 1000 forward passes per
//! iteration).
use criterion::{criterion_group, criterion_main, Criterion};
use diffusion::Sampler;
use generate::{generate, Conditions, Options, Unconditional};

fn bench(c: &mut Criterion) {
    let Some(path) = fileio::fixture("golden/dsg_random_init_state_dict.pt") else { return };
    let net = model::Checkpoint::load(&path, None).unwrap().denoiser().unwrap();
    let frames = 80;
    let audio: Vec<f32> = (0..frames * 1024).map(|i| (i as f32 * 0.01).sin()).collect();
    let cond = Conditions { frames, audio: &audio, audio_dim: 1024, text: None };
    let opts = |sampler, steps, guidance| Options {
        sampler,
        steps,
        guidance,
        speech_guidance: 1.0,
        unconditional: Unconditional::Null,
        emotion: vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        first_seed: vec![0.0; 8 * 1141],
        seed: 0,
    };
    let mut configs = vec![
        ("ddim50_4s", opts(Sampler::Ddim { eta: 0.0 }, 50, 1.0)),
        ("ddim50_guided_4s", opts(Sampler::Ddim { eta: 0.0 }, 50, 2.0)),
    ];
    if std::env::var_os("OHGESTURE_BENCH_DDPM").is_some() {
        configs.push(("ddpm1000_4s", opts(Sampler::Ddpm, 1000, 1.0)));
    }
    let mut group = c.benchmark_group("generate");
    group.sample_size(10);
    for (name, o) in &configs {
        group.bench_function(*name, |b| b.iter(|| generate(&net, &cond, o, |_| {}).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
