//! Cost of the sampler's own arithmetic per step on one 88 × 1141 window (the network excluded).
use criterion::{criterion_group, criterion_main, Criterion};
use diffusion::{ddim_step, ddpm_step, GaussianNoise, Schedule};
use std::hint::black_box;

fn steps(c: &mut Criterion) {
    let n = 88 * 1141;
    let s = Schedule::cosine(1000);
    let mut rng = GaussianNoise::new(0);
    let (mut x, mut x0, mut z, mut out) = (vec![0f32; n], vec![0f32; n], vec![0f32; n], vec![0f32; n]);
    rng.fill(&mut x);
    rng.fill(&mut x0);
    c.bench_function("noise_fill_88x1141", |b| b.iter(|| rng.fill(black_box(&mut z))));
    c.bench_function("ddpm_step_88x1141", |b| {
        b.iter(|| ddpm_step(&s, 500, &x, &x0, &z, black_box(&mut out)))
    });
    c.bench_function("ddim_step_88x1141", |b| {
        b.iter(|| ddim_step(&s, 500, 1.0, &x, &x0, &z, black_box(&mut out)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = steps
}
criterion_main!(benches);
