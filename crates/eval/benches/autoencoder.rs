//! One training epoch of the GENEA autoencoder (30-frame windows, stride 15, 13 upper-body joints, latent
//! 32, batch 64) on the fixture take `zeggs/067` (2065 frames → 136 windows). Skips without
//! OHGESTURE_FIXTURES.

use criterion::{criterion_group, criterion_main, Criterion};
use eval::autoencoder::{channel_major, Autoencoder, TrainOptions};
use eval::beat::ZEGGS_UPPER_BODY;
use eval::take::Take;
use eval::windows::{Normaliser, WindowSpec};

fn bench(c: &mut Criterion) {
    let Some(path) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let take = Take::read_bvh(&path).unwrap().select(&ZEGGS_UPPER_BODY).unwrap();
    let norm = Normaliser::fit(&[&take]).unwrap();
    let spec = WindowSpec::GENEA_30;
    let width = take.joints * 3;
    let windows = channel_major(&norm.windows(&take, spec).unwrap(), spec.frames, width);
    let opts = TrainOptions { epochs: 1, ..TrainOptions::default() };
    let mut ae = Autoencoder::genea(width, spec.frames, 32, 0).unwrap();
    let mut group = c.benchmark_group("autoencoder");
    group.sample_size(10);
    group.bench_function(format!("epoch_{}_windows", windows.len()), |bench| {
        bench.iter(|| ae.train(&windows, &opts, &mut |_, _| {}).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
