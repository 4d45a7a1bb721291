//! The convolutional parts: the feature extractor (7 strided convs, each with layer norm and GELU)
//! and the grouped, weight-normalised positional convolution. Both run as matrix products on
//! time-major activations: the rows a frame reads are contiguous, so im2col needs no copy.

use crate::layers::{gelu, LayerNorm, Mat, Weight};
use kernels::{product, MatMut, Ops};

/// Conv1d (no padding) + LayerNorm over channels + GELU (HF `WavLMLayerNormConvLayer`).
#[derive(Debug, Clone)]
pub struct ConvLayer {
    /// Weights as (out, kernel·in): `w[o][k·in + i] = torch_w[o][i][k]`.
    pub weight: Weight,
    pub bias: Option<Vec<f32>>,
    pub kernel: usize,
    pub stride: usize,
    pub in_channels: usize,
    pub norm: LayerNorm,
}

/// PyTorch's conv weight (out, in, k), C order, as (out, k·in) rows.
pub fn permute_conv_weight(torch_w: &[f32], out: usize, inp: usize, kernel: usize) -> Mat {
    let mut w = Mat::zeros(out, kernel * inp);
    for o in 0..out {
        for i in 0..inp {
            for k in 0..kernel {
                w.data[o * kernel * inp + k * inp + i] = torch_w[(o * inp + i) * kernel + k];
            }
        }
    }
    w
}

impl ConvLayer {
    /// `x` (T_in × in) → (T_out × out), T_out = (T_in − kernel) / stride + 1. `x.rows ≥ kernel`.
    pub fn forward(&self, x: &Mat) -> Mat {
        let t_out = (x.rows - self.kernel) / self.stride + 1;
        let out_ch = self.weight.mat.rows;
        let mut y = Mat::zeros(t_out, out_ch);
        let cols = self.kernel * self.in_channels;
        let frames = kernels::Mat::rows(&x.data, t_out, cols, self.stride * self.in_channels);
        let ops = Ops { bias: self.bias.as_deref(), ..Ops::default() };
        product(y.view_mut(), frames, self.weight.right(0, out_ch), ops);
        self.norm.forward_inplace(&mut y);
        gelu(&mut y.data);
        y
    }
}

/// HF `WavLMPositionalConvEmbedding`: grouped conv (kernel K, padding K/2, the last frame dropped when
/// K is even), then GELU. Its output is added to the hidden states.
#[derive(Debug, Clone)]
pub struct PosConv {
    /// The weight-normalised kernel as (hidden, K·in_per_group).
    pub weight: Weight,
    pub bias: Vec<f32>,
    pub kernel: usize,
    pub groups: usize,
}

impl PosConv {
    /// From PyTorch's weight norm with `dim=2`: `w[o,i,k] = g[k]·v[o,i,k] / ‖v[:,:,k]‖`; `v` is
    /// (hidden, hidden/groups, K), `g` has K values.
    pub fn from_weight_norm(
        g: &[f32],
        v: &[f32],
        bias: Vec<f32>,
        hidden: usize,
        groups: usize,
        kernel: usize,
    ) -> Self {
        let per_group = hidden / groups;
        let mut norms = vec![0.0f64; kernel];
        for (idx, &val) in v.iter().enumerate() {
            norms[idx % kernel] += (val as f64).powi(2);
        }
        let w: Vec<f32> = v
            .iter()
            .enumerate()
            .map(|(idx, &val)| {
                let k = idx % kernel;
                (g[k] as f64 * val as f64 / norms[k].sqrt()) as f32
            })
            .collect();
        let weight = Weight::new(permute_conv_weight(&w, hidden, per_group, kernel));
        Self { weight, bias, kernel, groups }
    }

    /// `x` (T × hidden) → the positional embedding (T × hidden).
    pub fn forward(&self, x: &Mat) -> Mat {
        let (t, hidden) = (x.rows, x.cols);
        let per_group = hidden / self.groups;
        let pad = self.kernel / 2;
        let mut y = Mat::zeros(t, hidden);
        let mut padded = vec![0.0f32; (t + 2 * pad) * per_group];
        for g in 0..self.groups {
            for r in 0..t {
                let src = &x.data[r * hidden + g * per_group..r * hidden + (g + 1) * per_group];
                padded[(r + pad) * per_group..(r + pad + 1) * per_group].copy_from_slice(src);
            }
            let frames = kernels::Mat::rows(&padded, t, self.kernel * per_group, per_group);
            let channels = g * per_group..(g + 1) * per_group;
            let dst = MatMut::rows(&mut y.data[channels.start..], t, per_group, hidden);
            let ops = Ops { bias: Some(&self.bias[channels.clone()]), ..Ops::default() };
            product(dst, frames, self.weight.right(channels.start, per_group), ops);
        }
        gelu(&mut y.data);
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct evaluation of a grouped 1-D convolution with zero padding, for reference.
    fn naive_conv(x: &Mat, w: &[f32], out: usize, groups: usize, k: usize, stride: usize, pad: usize) -> Mat {
        let inp = x.cols / groups;
        let per_out = out / groups;
        let t_out = (x.rows + 2 * pad - k) / stride + 1;
        let mut y = Mat::zeros(t_out, out);
        for t in 0..t_out {
            for o in 0..out {
                let g = o / per_out;
                let mut acc = 0.0f64;
                for kk in 0..k {
                    let src = (t * stride + kk) as isize - pad as isize;
                    if src < 0 || src as usize >= x.rows {
                        continue;
                    }
                    for i in 0..inp {
                        acc +=
                            (x.data[src as usize * x.cols + g * inp + i] * w[(o * inp + i) * k + kk]) as f64;
                    }
                }
                y.data[t * out + o] = acc as f32;
            }
        }
        y
    }

    fn pseudo(n: usize, seed: u32) -> Vec<f32> {
        (0..n).map(|i| (((i as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 500.0 - 1.0).collect()
    }

    #[test]
    fn strided_conv_matches_direct_evaluation() {
        let x = Mat { rows: 23, cols: 3, data: pseudo(69, 1) };
        let w = pseudo(4 * 3 * 5, 2);
        let layer = ConvLayer {
            weight: Weight::new(permute_conv_weight(&w, 4, 3, 5)),
            bias: None,
            kernel: 5,
            stride: 2,
            in_channels: 3,
            norm: LayerNorm { weight: vec![1.0; 4], bias: vec![0.0; 4], eps: 1e-5 },
        };
        let mut want = naive_conv(&x, &w, 4, 1, 5, 2, 0);
        layer.norm.forward_inplace(&mut want);
        gelu(&mut want.data);
        let got = layer.forward(&x);
        assert_eq!((got.rows, got.cols), (10, 4));
        for (a, b) in got.data.iter().zip(&want.data) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn grouped_pos_conv_matches_direct_evaluation() {
        let (hidden, groups, k) = (8, 2, 4);
        let x = Mat { rows: 9, cols: hidden, data: pseudo(72, 3) };
        let v = pseudo(hidden * 4 * k, 4);
        let g: Vec<f32> = (0..k).map(|i| 0.5 + i as f32).collect();
        let pc = PosConv::from_weight_norm(&g, &v, vec![0.1; hidden], hidden, groups, k);
        let mut w = v.clone();
        for kk in 0..k {
            let norm = (0..hidden * 4).map(|j| v[j * k + kk].powi(2)).sum::<f32>().sqrt();
            for j in 0..hidden * 4 {
                w[j * k + kk] = g[kk] * v[j * k + kk] / norm;
            }
        }
        let mut want = naive_conv(&x, &w, hidden, groups, k, 1, k / 2);
        want.data.truncate(9 * hidden); // SamePad: the extra last frame is dropped
        want.rows = 9;
        for v in want.data.iter_mut() {
            *v += 0.1;
        }
        gelu(&mut want.data);
        let got = pc.forward(&x);
        for (a, b) in got.data.iter().zip(&want.data) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}
