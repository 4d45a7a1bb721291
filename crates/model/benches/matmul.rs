//! The network's matrix products alone, on the shapes of one encoder layer and the output layer at 89
//! tokens (batch 1) and 178 (the guidance pair): a packed weight (`Linear::columns`, as inference runs
//! them), the same weight read in place (`kernels::matmul`, as training runs them) and a plain `gemm`
//! call. Throughput elements are FLOPs ("Gelem/s" reads as GFLOP/s).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use model::kernels::{matmul, Mat, MatMut};
use model::Linear;
use std::hint::black_box;

fn values(n: usize) -> Vec<f32> {
    (0..n).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("matmul");
    for rows in [89usize, 178] {
        for (k, n) in [(256usize, 768usize), (256, 1024), (1024, 256), (256, 1141)] {
            let ld = n + 16;
            let mut lin = Linear { d_in: k, d_out: n, ld, w: values(k * ld), b: vec![0.0; n], panels: None };
            lin.pack();
            let a = values(rows * k);
            let x = Mat::rows(&a, rows, k, k);
            let mut dst = vec![0.0f32; rows * n];
            group.throughput(Throughput::Elements((2 * rows * k * n) as u64));
            let shape = format!("{rows}x{k}x{n}");
            group.bench_function(format!("packed_{shape}"), |b| {
                b.iter(|| lin.columns(black_box(x), MatMut::rows(&mut dst, rows, n, n), 0, false, false))
            });
            group.bench_function(format!("in_place_{shape}"), |b| {
                b.iter(|| matmul(MatMut::rows(&mut dst, rows, n, n), black_box(x), lin.w_mat(), false))
            });
            group.bench_function(format!("gemm_{shape}"), |b| {
                // SAFETY: the three buffers have exactly the shapes and strides passed.
                b.iter(|| unsafe {
                    gemm::gemm(
                        rows,
                        n,
                        k,
                        dst.as_mut_ptr(),
                        1,
                        n as isize,
                        false,
                        black_box(&a).as_ptr(),
                        1,
                        k as isize,
                        lin.w.as_ptr(),
                        1,
                        ld as isize,
                        1.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::Rayon(0),
                    )
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
