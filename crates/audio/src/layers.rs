//! The speech networks' dense layers (WavLM's and Whisper's) on the shared CPU kernels (the `kernels`
//! crate, as the denoiser's): products in AVX-512 or AVX2 tiles from weights packed once at load (the
//! `gemm` crate on other CPUs), GELU and softmax. Only the layer norm is their own (moments in f64).

pub use crate::Mat;
use kernels::{product, Isa, Ops, Panels, PANEL};
use rayon::prelude::*;

/// A weight in PyTorch's layout, `(out × in)`, and its transpose `(in × out)` packed into panels once
/// where the kernels tile ([`Isa::has_tiles`]), so that products stream it rather than copy it.
#[derive(Debug, Clone)]
pub struct Weight {
    pub mat: Mat,
    panels: Option<Panels>,
}

impl Weight {
    pub fn new(mat: Mat) -> Self {
        let panels = Isa::current().has_tiles().then(|| Panels::pack(transpose(&mat, 0, mat.rows)));
        Self { mat, panels }
    }

    /// Output channels `first..first + n` as the `(in × n)` right operand of a product: from the panels
    /// where `first` starts one.
    pub fn right(&self, first: usize, n: usize) -> kernels::Weight<'_> {
        let packed = self.panels.as_ref().filter(|_| first.is_multiple_of(PANEL)).map(|p| (p, first / PANEL));
        kernels::Weight { mat: transpose(&self.mat, first, n), packed }
    }
}

/// Rows `first..first + n` of `w` (n × cols) as a (cols × n) view.
fn transpose(w: &Mat, first: usize, n: usize) -> kernels::Mat<'_> {
    kernels::Mat { data: &w.data[first * w.cols..], rows: w.cols, cols: n, rs: 1, cs: w.cols }
}

/// A linear layer `y = x Wᵀ + b` with PyTorch's weight layout (out × in).
#[derive(Debug, Clone)]
pub struct Linear {
    pub weight: Weight,
    pub bias: Option<Vec<f32>>,
}

impl Linear {
    pub fn new(weight: Mat, bias: Option<Vec<f32>>) -> Self {
        Self { weight: Weight::new(weight), bias }
    }

    /// `x` (T × in) → (T × out).
    pub fn forward(&self, x: &Mat) -> Mat {
        let out = self.weight.mat.rows;
        let mut y = Mat::zeros(x.rows, out);
        let ops = Ops { bias: self.bias.as_deref(), ..Ops::default() };
        product(y.view_mut(), x.view(), self.weight.right(0, out), ops);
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

pub use kernels::{gelu, softmax};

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
        let lin = Linear::new(w.clone(), Some(vec![1.0, -1.0]));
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
        gelu(&mut g);
        assert!((g[1] - 0.841_344_7).abs() < 1e-6 && (g[2] + 0.158_655_3).abs() < 1e-6 && g[0] == 0.0);
        let mut p = vec![1.0, 1.0, 1.0 + 2f32.ln()];
        softmax(&mut p);
        assert!((p[2] - 0.5).abs() < 1e-6);
    }
}
