//! The position-dependent parts of the network: the rotary rotation, the causal local attention
//! (PEERS.md §A.5–A.6) and the transformer's multi-head self-attention.

use crate::kernels::{dot, matmul, softmax_lanes, softmax_scaled, vectorised_fn, Mat, MatMut};
use crate::team::for_each_chunk_mut;

/// GPT-NeoX "rotate-half" rotary rotation of every `head`-wide slice of each `width`-wide token row, the
/// token in row r having position `first_position + r`. `inv_freq` has `head / 2` entries.
pub fn rotary(x: &mut [f32], width: usize, head: usize, inv_freq: &[f32], first_position: usize) {
    rotate(x, width, head, inv_freq, first_position, 1.0)
}

/// [`rotary`] with the angles multiplied by `sign`: +1 is the rotation, −1 its transpose (the rotation
/// by the opposite angle), which is its backward pass.
pub fn rotate(x: &mut [f32], width: usize, head: usize, inv_freq: &[f32], first_position: usize, sign: f32) {
    let half = head / 2;
    let mut cos = vec![0.0f32; half];
    let mut sin = vec![0.0f32; half];
    for (r, row) in x.chunks_exact_mut(width).enumerate() {
        let p = (first_position + r) as f32;
        for j in 0..half {
            let angle = p * inv_freq[j];
            (sin[j], cos[j]) = angle.sin_cos();
            sin[j] *= sign;
        }
        for h in row.chunks_exact_mut(head) {
            let (x1, x2) = h.split_at_mut(half);
            for j in 0..half {
                let (a, b) = (x1[j], x2[j]);
                x1[j] = a * cos[j] - b * sin[j];
                x2[j] = b * cos[j] + a * sin[j];
            }
        }
    }
}

/// The vendored `local_attention` with `causal=True, look_backward=1, look_forward=0`, no projections:
/// q = k = v = `x` (`frames × width` rows, `width / head` heads). Query p of window w sees the keys of
/// windows w−1 and w up to p. Window 0's "previous window" is padding of value −1, removed only by the
/// key mask, exactly as in the peers; `mask` (one flag per frame, true = keep) is that key mask.
pub fn local_attention(x: &[f32], out: &mut [f32], width: usize, head: usize, window: usize, mask: &[bool]) {
    let keys = LocalKeys { x, width, head, window, mask };
    let block = QUERY_BLOCK.div_ceil(window) * window;
    let heads = width / head;
    for_each_chunk_mut(out, block * width, |bi, out_block| {
        let mut probs = vec![0.0f32; block * heads * 2 * window];
        keys.queries(bi * block, out_block, &mut probs);
    });
}

/// The shared q = k = v tokens of [`local_attention`] (`frames × width` rows), one query at a time.
pub struct LocalKeys<'a> {
    pub x: &'a [f32],
    pub width: usize,
    pub head: usize,
    pub window: usize,
    /// One flag per frame, true = keep.
    pub mask: &'a [bool],
}

impl LocalKeys<'_> {
    fn row(&self, k: usize, h0: usize) -> &[f32] {
        &self.x[k * self.width + h0..k * self.width + h0 + self.head]
    }

    /// Queries `first..first + rows` of every head into the rows of `out` (`width` wide), leaving their
    /// probabilities in `probs` (`rows × heads × 2·window`: the previous window's slots, then the
    /// current one's).
    pub fn queries(&self, first: usize, out: &mut [f32], probs: &mut [f32]) {
        local_queries(self, first, out, probs)
    }

    /// Query `q` of the head starting at channel `h0` into `o`, its probabilities into `scores`
    /// (2·window slots).
    #[inline(always)]
    fn query(&self, q: usize, h0: usize, o: &mut [f32], scores: &mut [f32]) {
        let scale = (self.head as f32).powf(-0.5);
        let qv = self.row(q, h0);
        for (slot, s) in scores.iter_mut().enumerate() {
            *s = match visible_local_key(q, slot, self.window, self.mask) {
                Some(k) => dot(qv, self.row(k, h0)) * scale,
                None => -f32::MAX,
            };
        }
        softmax_lanes(scores);
        o.fill(0.0);
        for (slot, &p) in scores.iter().enumerate() {
            match local_key(q, slot, self.window) {
                _ if p == 0.0 => {}
                Some(k) => o.iter_mut().zip(self.row(k, h0)).for_each(|(o, v)| *o += p * v),
                None => o.iter_mut().for_each(|o| *o -= p),
            }
        }
    }
}

vectorised_fn! {
    fn local_queries(keys: &LocalKeys<'_>, first: usize, out: &mut [f32], probs: &mut [f32]) {
        let slots = 2 * keys.window;
        let heads = keys.width / keys.head;
        for (i, o_row) in out.chunks_exact_mut(keys.width).enumerate() {
            for h in 0..heads {
                let (h0, p) = (h * keys.head, &mut probs[(i * heads + h) * slots..][..slots]);
                keys.query(first + i, h0, &mut o_row[h0..h0 + keys.head], p);
            }
        }
    }
}

/// The key frame in slot `slot` (0..2·window) of query frame `q`: slots below `window` are the previous
/// window (`None`, padding, for window 0), the others the current window.
fn local_key(q: usize, slot: usize, window: usize) -> Option<usize> {
    (q / window * window + slot).checked_sub(window)
}

/// [`local_key`] where query `q` may attend to it: a frame, not after `q`, kept by `mask` (per frame).
pub(crate) fn visible_local_key(q: usize, slot: usize, window: usize, mask: &[bool]) -> Option<usize> {
    local_key(q, slot, window).filter(|&k| k <= q && mask[k])
}

/// Query rows per parallel task of the local attention.
const QUERY_BLOCK: usize = 45;

/// Multi-head scaled dot-product self-attention of one sequence, keeping the probabilities: `qkv` is
/// `tokens × 3·width` (`[q | k | v]`), `out` `tokens × width`, `probs` `heads × tokens × tokens`. Each
/// head is two matrix products on strided views of `qkv` (scores q·kᵀ, then probabilities·v), so the
/// multiply-adds run in the matrix kernel: at 89 tokens about three times faster than loops over keys.
/// The heads run in parallel.
pub fn self_attention(qkv: &[f32], out: &mut [f32], probs: &mut [f32], width: usize, heads: usize) {
    let tokens = qkv.len() / (3 * width);
    let head = width / heads;
    let scale = (head as f32).powf(-0.5);
    let probs = &mut probs[..heads * tokens * tokens];
    for_each_chunk_mut(probs, tokens * tokens, |h, p| {
        let q = Mat::rows(&qkv[h * head..], tokens, head, 3 * width);
        let k_t = Mat { data: &qkv[width + h * head..], rows: head, cols: tokens, rs: 1, cs: 3 * width };
        matmul(MatMut::rows(p, tokens, tokens, tokens), q, k_t, false);
        p.chunks_exact_mut(tokens).for_each(|row| softmax_scaled(row, scale));
    });
    // Each head's output columns are interleaved with the others' in `out`: gather them per head first.
    let mut per_head = vec![0.0f32; heads * tokens * head];
    for_each_chunk_mut(&mut per_head, tokens * head, |h, o| {
        let p = Mat::rows(&probs[h * tokens * tokens..], tokens, tokens, tokens);
        let v = Mat::rows(&qkv[2 * width + h * head..], tokens, head, 3 * width);
        matmul(MatMut::rows(o, tokens, head, head), p, v, false);
    });
    for (t, row) in out.chunks_exact_mut(width).take(tokens).enumerate() {
        for (h, dst) in row.chunks_exact_mut(head).enumerate() {
            dst.copy_from_slice(&per_head[(h * tokens + t) * head..][..head]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotary_position_zero_is_identity_and_rotation_keeps_norm() {
        let inv: Vec<f32> = (0..2).map(|j| 1.0 / 10000f32.powf(2.0 * j as f32 / 4.0)).collect();
        let mut x = vec![1.0, 2.0, 3.0, 4.0, 1.0, 2.0, 3.0, 4.0];
        rotary(&mut x, 4, 4, &inv, 0);
        assert_eq!(&x[..4], &[1.0, 2.0, 3.0, 4.0]);
        // Row 1 (position 1): pair (x[j], x[j+2]) rotated by angle inv[j].
        let (s, c) = 1f32.sin_cos();
        assert!((x[4] - (1.0 * c - 3.0 * s)).abs() < 1e-6 && (x[6] - (3.0 * c + 1.0 * s)).abs() < 1e-6);
        let n0: f32 = [1.0f32, 3.0].iter().map(|v| v * v).sum();
        assert!((x[4] * x[4] + x[6] * x[6] - n0).abs() < 1e-5);
    }

    #[test]
    fn local_attention_is_causal_and_windowed() {
        // 1 head of width 2, window 2, 6 frames; query 0 sees only itself, so its output is its value.
        let x: Vec<f32> = (0..12).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut out = vec![0.0; 12];
        local_attention(&x, &mut out, 2, 2, 2, &[true; 6]);
        assert!((out[0] - x[0]).abs() < 1e-6 && (out[1] - x[1]).abs() < 1e-6);
        // Changing frame 5 changes nothing before it; changing frame 1 changes frames 1..3 only
        // (frame 4 is in window 2, which looks back at window 1 = frames 2, 3).
        for (changed, affected) in [(5usize, 5..6), (1, 1..4)] {
            let mut y = x.clone();
            y[changed * 2] += 1.0;
            let mut out2 = vec![0.0; 12];
            local_attention(&y, &mut out2, 2, 2, 2, &[true; 6]);
            for f in 0..6 {
                let moved = (out2[2 * f] - out[2 * f]).abs() + (out2[2 * f + 1] - out[2 * f + 1]).abs() > 0.0;
                assert_eq!(moved, affected.contains(&f), "frame {f} after changing {changed}");
            }
        }
    }

    #[test]
    fn a_fully_masked_query_averages_the_padding_as_the_peers_do() {
        let x = vec![0.5f32, 0.25];
        let mut out = vec![0.0; 2];
        local_attention(&x, &mut out, 1, 1, 1, &[false, true]);
        // Query 0: two slots, padding (−1) and itself, both masked → uniform → (−1 + 0.5)/2.
        assert!((out[0] + 0.25).abs() < 1e-7, "{out:?}");
    }
}
