//! Throughput of the 1141-d features: encode (BVH → features) and decode (features → BVH), in frames
//! per second, on the real ZeroEGGS take (needs OHGESTURE_FIXTURES; skipped without it).
//!
//! cargo bench -p motion --bench features -- --warm-up-time 1 --measurement-time 3

use criterion::{Criterion, Throughput};
use motion::features::{decode, encode_bvh, DecodeOptions, FrameRate};
use motion::{Bvh, ReadOptions};
use std::hint::black_box;

fn main() {
    let Some(path) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let bvh = Bvh::read(&path, ReadOptions::default()).expect("the take reads");
    let mut c = Criterion::default().sample_size(10).configure_from_args();

    let mut group = c.benchmark_group("features");
    group.throughput(Throughput::Elements(bvh.frames() as u64));
    group.bench_function("encode_native_30fps", |b| {
        b.iter(|| encode_bvh(black_box(&bvh), FrameRate::Native).expect("encodes"))
    });
    let at_20 = encode_bvh(&bvh, FrameRate::Fps(20.0)).expect("encodes");
    group.throughput(Throughput::Elements(at_20.frames as u64));
    group.bench_function("decode_20fps_smooth_slerp_to_60fps", |b| {
        b.iter(|| decode(black_box(&at_20.values), &DecodeOptions::default()).expect("decodes"))
    });
    let peers = DecodeOptions { repeat_frames: true, ..DecodeOptions::default() };
    group.bench_function("decode_20fps_smooth_repeat_to_60fps", |b| {
        b.iter(|| decode(black_box(&at_20.values), &peers).expect("decodes"))
    });
    group.finish();
    c.final_summary();
}
