//! WavLM self-attention with the gated relative position bias (HF `WavLMAttention`).

use crate::layers::{sigmoid, softmax, Linear, Mat};
use kernels::matmul;
use rayon::prelude::*;

/// T5-style relative position buckets (HF `_relative_positions_bucket`): half the buckets for keys
/// after the query, exact below `num_buckets/4`, logarithmic up to `max_distance`. Row-major T × T,
/// entry (t, s) is the bucket of `s − t`. The logarithm is taken in f32, as PyTorch does.
pub fn position_buckets(t: usize, num_buckets: usize, max_distance: usize) -> Vec<u32> {
    let half = num_buckets / 2;
    let max_exact = half / 2;
    let log_range = (max_distance as f64 / max_exact as f64).ln();
    let mut out = Vec::with_capacity(t * t);
    for q in 0..t {
        for k in 0..t {
            let rel = k as i64 - q as i64;
            let base = if rel > 0 { half } else { 0 };
            let dist = rel.unsigned_abs() as usize;
            let bucket = if dist < max_exact {
                dist
            } else {
                let large =
                    (dist as f32 / max_exact as f32).ln() / log_range as f32 * (half - max_exact) as f32;
                ((max_exact as f32 + large) as usize).min(half - 1)
            };
            out.push((base + bucket) as u32);
        }
    }
    out
}

/// One attention block: fused q/k/v projection, per-head gate from the block's (normalised) input.
#[derive(Debug, Clone)]
pub struct Attention {
    /// q, k and v stacked: (3·hidden × hidden).
    pub qkv: Linear,
    pub out_proj: Linear,
    /// `gru_rel_pos_linear`: (8 × head_dim).
    pub gate: Linear,
    /// `gru_rel_pos_const`, one per head.
    pub gate_const: Vec<f32>,
    pub heads: usize,
}

impl Attention {
    /// `x` (T × hidden, after the layer's layer norm); `buckets` from [`position_buckets`];
    /// `rel_embed` (num_buckets × heads), layer 0's `rel_attn_embed`.
    pub fn forward(&self, x: &Mat, buckets: &[u32], rel_embed: &Mat) -> Mat {
        let (t, hidden) = (x.rows, x.cols);
        let head_dim = hidden / self.heads;
        let qkv = self.qkv.forward(x);
        let gates = self.gates(x);
        let scale = (head_dim as f32).powf(-0.5);
        let per_head: Vec<Mat> = (0..self.heads)
            .into_par_iter()
            .map(|h| {
                let at = |first: usize| kernels::Mat::rows(&qkv.data[first..], t, head_dim, 3 * hidden);
                let (q, k, v) = (at(h * head_dim), at(hidden + h * head_dim), at(2 * hidden + h * head_dim));
                let mut logits = Mat::zeros(t, t);
                matmul(logits.view_mut(), q, k.t(), false);
                for (qi, row) in logits.data.chunks_exact_mut(t).enumerate() {
                    let gate = gates[h * t + qi];
                    let bucket_row = &buckets[qi * t..(qi + 1) * t];
                    for (v, &b) in row.iter_mut().zip(bucket_row) {
                        *v = *v * scale + gate * rel_embed.data[b as usize * self.heads + h];
                    }
                    softmax(row);
                }
                let mut out = Mat::zeros(t, head_dim);
                matmul(out.view_mut(), logits.view(), v, false);
                out
            })
            .collect();
        let mut context = Mat::zeros(t, hidden);
        for (h, out) in per_head.iter().enumerate() {
            for r in 0..t {
                context.data[r * hidden + h * head_dim..r * hidden + (h + 1) * head_dim]
                    .copy_from_slice(out.row(r));
            }
        }
        self.out_proj.forward(&context)
    }

    /// The gate per head and query frame, (heads × T): with `p = gate(x_head)` (8 values),
    /// `a = σ(p₀+…+p₃)`, `b = σ(p₄+…+p₇)`, gate = `a·(b·c_h − 1) + 2`.
    fn gates(&self, x: &Mat) -> Vec<f32> {
        let (t, hidden) = (x.rows, x.cols);
        let head_dim = hidden / self.heads;
        let w = &self.gate.weight.mat;
        let b = self.gate.bias.as_deref();
        let mut gates = vec![0.0f32; self.heads * t];
        for r in 0..t {
            for h in 0..self.heads {
                let xh = &x.data[r * hidden + h * head_dim..r * hidden + (h + 1) * head_dim];
                let proj = |j: usize| -> f32 {
                    let dot: f32 = w.row(j).iter().zip(xh).map(|(a, b)| a * b).sum();
                    dot + b.map_or(0.0, |b| b[j])
                };
                let a = sigmoid((0..4).map(proj).sum());
                let g = sigmoid((4..8).map(proj).sum());
                gates[h * t + r] = a * (g * self.gate_const[h] - 1.0) + 2.0;
            }
        }
        gates
    }
}

#[cfg(test)]
mod tests {
    use super::position_buckets;

    #[test]
    fn buckets_follow_hf() {
        // num_buckets 320, max_distance 800: exact below 80, log above, keys after the query +160.
        let b = position_buckets(300, 320, 800);
        let at = |q: usize, k: usize| b[q * 300 + k];
        assert_eq!(at(0, 0), 0);
        assert_eq!(at(5, 0), 5);
        assert_eq!(at(0, 5), 165);
        assert_eq!(at(79, 0), 79);
        assert_eq!(at(80, 0), 80);
        // 80 + ln(218/80)/ln(10)·80 = 114.8 → 114
        assert_eq!(at(218, 0), 114);
        assert_eq!(at(0, 218), 274);
    }
}
