//! The few dense kernels WavLM needs, in f32: strided matrix products (the `gemm` crate, AVX-512
//! kernels), layer norm, GELU, softmax.

pub use crate::Mat;
use rayon::prelude::*;

/// A strided read-only matrix inside a slice: element (r, c) is `data[offset + r·row_stride + c·col_stride]`.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    pub data: &'a [f32],
    pub offset: usize,
    pub rows: usize,
    pub cols: usize,
    pub row_stride: usize,
    pub col_stride: usize,
}

/// The whole matrix as a gemm operand.
pub fn view(m: &Mat) -> View<'_> {
    View { data: &m.data, offset: 0, rows: m.rows, cols: m.cols, row_stride: m.cols, col_stride: 1 }
}

impl View<'_> {
    /// Whether every element lies inside `data`.
    fn in_bounds(&self) -> bool {
        self.rows == 0
            || self.cols == 0
            || self.offset + (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride
                < self.data.len()
    }
}

/// Whether large products use all rayon threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Threads {
    Single,
    All,
}

/// `dst[r·dst_row_stride + c] (+)= Σ_k a[r,k]·b[k,c]` for r < a.rows, c < b.cols. With `accumulate` the
/// product is added to `dst`, otherwise it replaces it.
///
/// Panics if the shapes disagree or a view or `dst` is too short (a bug in the caller, not bad input).
pub fn matmul(dst: &mut [f32], dst_row_stride: usize, a: View, b: View, accumulate: bool, threads: Threads) {
    assert_eq!(a.cols, b.rows, "matmul: inner dimensions");
    assert!(a.in_bounds() && b.in_bounds(), "matmul: view out of bounds");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    if m == 0 || n == 0 {
        return;
    }
    assert!((m - 1) * dst_row_stride + n <= dst.len(), "matmul: destination too short");
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                dst[r * dst_row_stride..r * dst_row_stride + n].fill(0.0);
            }
        }
        return;
    }
    let parallelism = match threads {
        Threads::Single => gemm::Parallelism::None,
        Threads::All => gemm::Parallelism::Rayon(0),
    };
    // SAFETY: all three operands were checked to lie inside their slices for the given shapes and
    // strides, `dst` is borrowed mutably and cannot alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_row_stride as isize,
            accumulate,
            a.data.as_ptr().add(a.offset),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr().add(b.offset),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// A linear layer `y = x Wᵀ + b` with PyTorch's weight layout (out × in).
#[derive(Debug, Clone)]
pub struct Linear {
    pub weight: Mat,
    pub bias: Option<Vec<f32>>,
}

impl Linear {
    /// `x` (T × in) → (T × out).
    pub fn forward(&self, x: &Mat) -> Mat {
        let w = &self.weight;
        let mut y = Mat::zeros(x.rows, w.rows);
        if let Some(b) = &self.bias {
            for row in y.data.chunks_exact_mut(w.rows) {
                row.copy_from_slice(b);
            }
        }
        let wt =
            View { data: &w.data, offset: 0, rows: w.cols, cols: w.rows, row_stride: 1, col_stride: w.cols };
        matmul(&mut y.data, w.rows, view(x), wt, self.bias.is_some(), Threads::All);
        y
    }
}

/// Layer norm over each row (the channels), with affine weight and bias.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub eps: f64,
}

impl LayerNorm {
    pub fn forward_inplace(&self, x: &mut Mat) {
        let cols = x.cols;
        x.data.par_chunks_mut(cols.max(1) * 64).for_each(|block| {
            for row in block.chunks_exact_mut(cols) {
                self.row(row);
            }
        });
    }

    pub fn forward(&self, x: &Mat) -> Mat {
        let mut y = x.clone();
        self.forward_inplace(&mut y);
        y
    }

    fn row(&self, row: &mut [f32]) {
        let n = row.len() as f64;
        let mean = row.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = row.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        let inv = 1.0 / (var + self.eps).sqrt();
        for ((v, &w), &b) in row.iter_mut().zip(&self.weight).zip(&self.bias) {
            *v = ((*v as f64 - mean) * inv) as f32 * w + b;
        }
    }
}

/// The exact GELU, `x·Φ(x) = ½x(1 + erf(x/√2))` (PyTorch's default), in place, in parallel.
pub fn gelu_inplace(x: &mut [f32]) {
    x.par_chunks_mut(1 << 14).for_each(|chunk| {
        for v in chunk {
            *v = 0.5 * *v * (1.0 + libm::erff(*v * std::f32::consts::FRAC_1_SQRT_2));
        }
    });
}

/// Softmax of one row, in place (max-subtracted, f32 like PyTorch).
pub fn softmax_inplace(row: &mut [f32]) {
    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0f32;
    for v in row.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    let inv = 1.0 / sum;
    for v in row.iter_mut() {
        *v *= inv;
    }
}

pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strided_matmul_matches_naive() {
        let a = Mat { rows: 3, cols: 4, data: (0..12).map(|v| v as f32 * 0.5 - 2.0).collect() };
        let w = Mat { rows: 2, cols: 4, data: (0..8).map(|v| (v as f32).sin()).collect() };
        let lin = Linear { weight: w.clone(), bias: Some(vec![1.0, -1.0]) };
        let y = lin.forward(&a);
        for r in 0..3 {
            for o in 0..2 {
                let want: f32 =
                    (0..4).map(|i| a.data[r * 4 + i] * w.data[o * 4 + i]).sum::<f32>() + [1.0, -1.0][o];
                assert!((y.data[r * 2 + o] - want).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn layer_norm_and_gelu_values() {
        let ln = LayerNorm { weight: vec![1.0; 4], bias: vec![0.0; 4], eps: 0.0 };
        let mut x = Mat { rows: 1, cols: 4, data: vec![1.0, 2.0, 3.0, 4.0] };
        ln.forward_inplace(&mut x);
        let s = 1.25f32.sqrt();
        for (v, w) in x.data.iter().zip([-1.5 / s, -0.5 / s, 0.5 / s, 1.5 / s]) {
            assert!((v - w).abs() < 1e-6);
        }
        let mut g = vec![0.0, 1.0, -1.0];
        gelu_inplace(&mut g);
        assert!((g[1] - 0.841_344_7).abs() < 1e-6 && (g[2] + 0.158_655_3).abs() < 1e-6 && g[0] == 0.0);
        let mut p = vec![1.0, 1.0, 1.0 + 2f32.ln()];
        softmax_inplace(&mut p);
        assert!((p[2] - 0.5).abs() < 1e-6);
    }
}
