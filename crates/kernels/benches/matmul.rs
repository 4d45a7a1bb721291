//! The network's matrix products alone, on the shapes of one encoder layer and the output layer at 89
//! tokens (batch 1) and 178 (the guidance pair), on every path this CPU has: a packed weight (as
//! inference runs them), the same weight read in place (as training runs them), and a plain `gemm`
//! call with all threads as the reference. Throughput elements are FLOPs ("Gelem/s" reads as GFLOP/s).
//! The products run inside a thread team of all cores, as in a forward pass.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use kernels::{product_on, team, Isa, Mat, MatMut, Ops, Panels, Weight};
use std::hint::black_box;

fn values(n: usize) -> Vec<f32> {
    (0..n).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect()
}

fn bench(c: &mut Criterion) {
    let threads = rayon::current_num_threads();
    let mut group = c.benchmark_group("matmul");
    for rows in [89usize, 178] {
        for (k, n) in [(256usize, 768usize), (256, 1024), (1024, 256), (256, 1141)] {
            let ld = n + 16;
            let w = values(k * ld);
            let w_mat = Mat::rows(&w, k, n, ld);
            let panels = Panels::pack(w_mat);
            let a = values(rows * k);
            let x = Mat::rows(&a, rows, k, k);
            let mut dst = vec![0.0f32; rows * n];
            group.throughput(Throughput::Elements((2 * rows * k * n) as u64));
            let shape = format!("{rows}x{k}x{n}");
            for isa in Isa::supported_all() {
                for (layout, packed) in [("packed", Some((&panels, 0))), ("in_place", None)] {
                    if packed.is_some() && !isa.has_tiles() {
                        continue;
                    }
                    group.bench_function(format!("{isa}_{layout}_{shape}"), |b| {
                        team::run(threads, || {
                            b.iter(|| {
                                let dst = MatMut::rows(&mut dst, rows, n, n);
                                product_on(
                                    isa,
                                    dst,
                                    black_box(x),
                                    Weight { mat: w_mat, packed },
                                    Ops::default(),
                                )
                            })
                        })
                    });
                }
            }
            group.bench_function(format!("gemm_crate_{shape}"), |b| {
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
                        w.as_ptr(),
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
