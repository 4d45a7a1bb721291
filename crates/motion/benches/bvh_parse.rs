//! Parse throughput (MB/s) of the BVH reader on the ZeroEGGS take (3.8 MB, 75 joints, 2065 frames),
//! and of the canonical writer. Skips, saying why, when `OHGESTURE_FIXTURES` is unset.
//!
//! `cargo bench -p motion --bench bvh_parse -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motion::{Bvh, ReadOptions};
use std::hint::black_box;

fn parse(c: &mut Criterion) {
    let Some(path) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let bytes = std::fs::read(&path).expect("read the ZeroEGGS take");
    let mut group = c.benchmark_group("bvh");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("parse_zeggs_067", |b| {
        b.iter(|| Bvh::parse_bytes(black_box(&bytes), &path, ReadOptions::default()).expect("parses"))
    });
    let bvh = Bvh::parse_bytes(&bytes, &path, ReadOptions::default()).expect("parses");
    group.bench_function("write_zeggs_067", |b| b.iter(|| black_box(&bvh).to_string()));
    group.finish();
}

criterion_group!(benches, parse);
criterion_main!(benches);
