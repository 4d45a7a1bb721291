//! Fréchet distance at 32 (the autoencoder latent), 256 and 1141 (the motion features) dimensions, each
//! from 3000 samples a side (two symmetric eigendecompositions of dims × dims per call).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use eval::frechet::{frechet_distance, Gaussian};

fn samples(rows: usize, dims: usize, seed: u64) -> Vec<f64> {
    let mut state = seed;
    (0..rows * dims)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let rows = 3000;
    let mut group = c.benchmark_group("frechet");
    group.sample_size(10);
    for dims in [32, 256, 1141] {
        let a = Gaussian::fit(&samples(rows, dims, 1), rows, dims).unwrap();
        let b = Gaussian::fit(&samples(rows, dims, 2), rows, dims).unwrap();
        group.bench_with_input(BenchmarkId::new("distance", dims), &dims, |bench, _| {
            bench.iter(|| frechet_distance(&a, &b).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
