//! Fréchet distance at the 1141-d feature size (two symmetric eigendecompositions of 1141 × 1141).

use criterion::{criterion_group, criterion_main, Criterion};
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
    let (rows, dims) = (2000, 1141);
    let a = Gaussian::fit(&samples(rows, dims, 1), rows, dims).unwrap();
    let b = Gaussian::fit(&samples(rows, dims, 2), rows, dims).unwrap();
    let mut group = c.benchmark_group("frechet");
    group.sample_size(10);
    group.bench_function("distance_1141d", |bench| bench.iter(|| frechet_distance(&a, &b).unwrap()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
