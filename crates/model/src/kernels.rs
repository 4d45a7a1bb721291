//! CPU kernels of the forward pass: matrix multiply (the `gemm` crate), LayerNorm, GELU, SiLU, softmax.
//!
//! All matrices are f32 views with explicit row and column strides (in elements).

use crate::weights::{LayerNorm, Linear};

/// A strided read-only matrix: element (r, c) is `data[r·rs + c·cs]`.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// A row-major `rows × cols` matrix with row stride `rs`, starting at `data[0]`.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize, rs: usize) -> Self {
        Self { data, rows, cols, rs, cs: 1 }
    }

    fn end(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            0
        } else {
            (self.rows - 1) * self.rs + (self.cols - 1) * self.cs + 1
        }
    }
}

/// A strided mutable matrix.
pub struct MatMut<'a> {
    pub data: &'a mut [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> MatMut<'a> {
    pub fn rows(data: &'a mut [f32], rows: usize, cols: usize, rs: usize) -> Self {
        Self { data, rows, cols, rs, cs: 1 }
    }

    /// Sets every row to `row` (a bias), so that an accumulating product adds to it.
    pub fn fill_rows(&mut self, row: &[f32]) {
        assert_eq!(row.len(), self.cols);
        for r in 0..self.rows {
            for (c, &v) in row.iter().enumerate() {
                self.data[r * self.rs + c * self.cs] = v;
            }
        }
    }

    /// Adds `row` (a bias) to every row.
    pub fn add_rows(&mut self, row: &[f32]) {
        assert_eq!(row.len(), self.cols);
        for r in 0..self.rows {
            for (c, &v) in row.iter().enumerate() {
                self.data[r * self.rs + c * self.cs] += v;
            }
        }
    }
}

/// Rows of a row-major destination per `gemm` call. Above 8·NR = 48 (its AVX-512 f32 kernel's
/// `lhs packing threshold`) `gemm` repacks the weight operand on every call, which costs more than it saves
/// at our sizes; row blocks also give the threads their work.
const ROW_BLOCK: usize = 48;

/// Multiply-adds below which a product runs on the calling thread.
const PARALLEL_WORK: usize = 1 << 20;

/// `dst = (accumulate ? dst : 0) + a·b`. Row-major destinations are cut into row blocks that run in
/// parallel (rayon), each a single-threaded `gemm` call.
pub fn matmul(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool) {
    assert!(a.rows == dst.rows && b.cols == dst.cols && a.cols == b.rows, "matmul shapes do not agree");
    assert!(a.end() <= a.data.len() && b.end() <= b.data.len(), "matmul operand out of bounds");
    let dst_end = if dst.rows == 0 || dst.cols == 0 {
        0
    } else {
        (dst.rows - 1) * dst.rs + (dst.cols - 1) * dst.cs + 1
    };
    assert!(dst_end <= dst.data.len(), "matmul destination out of bounds");
    if dst.rows == 0 || dst.cols == 0 {
        return;
    }
    let work = dst.rows * dst.cols * a.cols;
    if dst.cs != 1 || dst.rs < dst.cols {
        let threads =
            if work >= PARALLEL_WORK { gemm::Parallelism::Rayon(0) } else { gemm::Parallelism::None };
        return gemm_call(dst, a, b, accumulate, threads);
    }
    let blocks = dst.rows.div_ceil(ROW_BLOCK);
    let per_block = dst.rows.div_ceil(blocks);
    let (cols, rs) = (dst.cols, dst.rs);
    let mut parts = Vec::with_capacity(blocks);
    let (mut rest, mut first) = (dst.data, 0);
    while first < dst.rows {
        let rows = per_block.min(dst.rows - first);
        let (head, tail) = rest.split_at_mut((rows * rs).min(rest.len()));
        parts.push((first, MatMut { data: head, rows, cols, rs, cs: 1 }));
        (rest, first) = (tail, first + rows);
    }
    let run = |(first, part): (usize, MatMut<'_>)| {
        let a_part = Mat { data: &a.data[first * a.rs..], rows: part.rows, ..a };
        gemm_call(part, a_part, b, accumulate, gemm::Parallelism::None)
    };
    if work >= PARALLEL_WORK && parts.len() > 1 {
        use rayon::prelude::*;
        parts.into_par_iter().for_each(run);
    } else {
        parts.into_iter().for_each(run);
    }
}

/// One `gemm` call on views that `matmul` has bounds-checked.
fn gemm_call(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool, threads: gemm::Parallelism) {
    // SAFETY: `matmul` checked that every index of the three views is inside its slice; `dst` is a
    // unique borrow, so it does not alias the inputs.
    unsafe {
        gemm::gemm(
            dst.rows,
            dst.cols,
            a.cols,
            dst.data.as_mut_ptr(),
            dst.cs as isize,
            dst.rs as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            threads,
        );
    }
}

impl Linear {
    /// The weight as a `[d_in, d_out]` matrix.
    pub fn w_mat(&self) -> Mat<'_> {
        Mat::rows(&self.w, self.d_in, self.d_out, self.ld)
    }

    /// `dst = x·W + b` for the rows of `x`.
    pub fn apply(&self, x: Mat<'_>, mut dst: MatMut<'_>) {
        dst.fill_rows(&self.b);
        matmul(dst, x, self.w_mat(), true);
    }

    /// `dst += x·W + b` for the rows of `x`.
    pub fn apply_add(&self, x: Mat<'_>, mut dst: MatMut<'_>) {
        dst.add_rows(&self.b);
        matmul(dst, x, self.w_mat(), true);
    }
}

/// LayerNorm of each `width`-wide row of `x`, in place (two-pass mean and variance in f32).
pub fn layer_norm(x: &mut [f32], width: usize, norm: &LayerNorm, eps: f32) {
    for row in x.chunks_exact_mut(width) {
        let mean = row.iter().sum::<f32>() / width as f32;
        let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / width as f32;
        let inv = 1.0 / (var + eps).sqrt();
        for ((v, g), b) in row.iter_mut().zip(&norm.gamma).zip(&norm.beta) {
            *v = (*v - mean) * inv * g + b;
        }
    }
}

/// erf for f32: the rational approximation of Eigen (`generic_fast_erf_float`), exact to a few ulp,
/// branch-free so that it vectorises.
#[inline]
pub fn erf(x: f32) -> f32 {
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let mut p = -2.726_142_3e-10_f32;
    for c in
        [2.770_681_4e-08, -2.101_024e-06, -5.692_506_4e-05, -7.349_906_3e-04, -2.954_6e-3, -1.609_603_3e-02]
    {
        p = p * x2 + c;
    }
    let mut q = -1.456_607_2e-05_f32;
    for c in [-2.133_740_6e-04, -1.682_827e-03, -7.373_329_2e-03, -1.426_474e-02] {
        q = q * x2 + c;
    }
    x * p / q
}

/// Exact (erf) GELU in place: `x·(1 + erf(x/√2))/2`, in parallel blocks.
pub fn gelu(x: &mut [f32]) {
    use rayon::prelude::*;
    x.par_chunks_mut(1 << 14).for_each(|block| {
        for v in block.iter_mut() {
            *v = 0.5 * *v * (1.0 + erf(*v * std::f32::consts::FRAC_1_SQRT_2));
        }
    });
}

/// SiLU in place: `x·σ(x)`.
pub fn silu(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v /= 1.0 + (-*v).exp();
    }
}

/// Softmax of a row in place.
pub fn softmax(row: &mut [f32]) {
    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for v in row.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    let inv = 1.0 / sum;
    for v in row.iter_mut() {
        *v *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_libm() {
        let mut worst = 0.0f64;
        for i in -6000..=6000 {
            let x = i as f32 * 1e-3;
            worst = worst.max((erf(x) as f64 - libm::erf(x as f64)).abs());
        }
        assert!(worst < 5e-7, "erf max error {worst}");
    }

    #[test]
    fn strided_matmul_matches_naive() {
        // a: 3×2 stored transposed (column-major), b: 2×4 row-major, dst accumulates onto a bias.
        let a_t = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // a = [[1,4],[2,5],[3,6]]
        let b = [1.0, 0.0, -1.0, 2.0, 0.5, 1.0, 1.0, 0.0];
        let lin = Linear { d_in: 2, d_out: 4, ld: 4, w: b.to_vec(), b: vec![10.0, 20.0, 30.0, 40.0] };
        let mut out = vec![0.0; 12];
        lin.apply(Mat { data: &a_t, rows: 3, cols: 2, rs: 1, cs: 3 }, MatMut::rows(&mut out, 3, 4, 4));
        for r in 0..3 {
            for c in 0..4 {
                let want = lin.b[c] + a_t[r] * b[c] + a_t[3 + r] * b[4 + c];
                assert!((out[r * 4 + c] - want).abs() < 1e-6, "({r},{c}) {} vs {want}", out[r * 4 + c]);
            }
        }
    }

    #[test]
    fn softmax_and_layer_norm() {
        let mut row = [1.0, 2.0, 3.0, -f32::MAX];
        softmax(&mut row);
        let e = [1.0f32, 1f32.exp(), 2f32.exp()];
        let s: f32 = e.iter().sum();
        for i in 0..3 {
            assert!((row[i] - e[i] / s).abs() < 1e-7);
        }
        assert_eq!(row[3], 0.0);
        let mut x = [1.0, 2.0, 3.0, 4.0];
        layer_norm(&mut x, 4, &LayerNorm { gamma: vec![2.0; 4], beta: vec![1.0; 4] }, 0.0);
        let inv = 1.0 / 1.25f32.sqrt();
        assert!((x[0] - (1.0 - 1.5 * inv * 2.0)).abs() < 1e-6, "{x:?}");
    }
}
