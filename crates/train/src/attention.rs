//! The attentions of the denoiser with their probabilities saved, their backward passes, and the transpose
//! of the rotary rotation. One call handles one sample; callers run samples in parallel.
//!
//! Forward arithmetic is `model::attention`'s (the local attention calls its query; self-attention
//! follows it operation for operation), so the tape reproduces `Denoiser::forward`.

use model::attention::LocalKeys;
use model::kernels::{matmul, vectorised_fn, Mat, MatMut};

pub use model::attention::rotate;

/// Shape of the causal local attention of one sample: q = k = v = `frames × width` rows, heads of `head`
/// channels, windows of `window` frames; every key is valid (training windows are never masked).
#[derive(Clone, Copy)]
pub struct Local {
    pub width: usize,
    pub head: usize,
    pub window: usize,
}

impl Local {
    /// Probability slots per query and head: the previous window and the current one.
    pub fn slots(&self) -> usize {
        2 * self.window
    }

    /// The key of `slot` for query `q`, if it is a real frame the query may see.
    fn key(&self, q: usize, slot: usize) -> Option<usize> {
        let w = q / self.window;
        (w * self.window + slot).checked_sub(self.window).filter(|&k| k <= q)
    }

    /// Forward: `out` (frames × width) and the probabilities `probs` (frames × heads × slots), through
    /// the network's own queries ([`model::attention::LocalKeys`]) with every key kept.
    pub fn forward(&self, x: &[f32], out: &mut [f32], probs: &mut [f32]) {
        let mask = vec![true; x.len() / self.width];
        let keys = LocalKeys { x, width: self.width, head: self.head, window: self.window, mask: &mask };
        keys.queries(0, out, probs)
    }

    /// Backward: `dx` (overwritten) from `dout`, the forward input `x` and its `probs`. Since q = k = v,
    /// each query contributes to its own row (through q) and to its keys' rows (through k and v).
    pub fn backward(&self, x: &[f32], probs: &[f32], dout: &[f32], dx: &mut [f32]) {
        local_backward(self, x, probs, dout, dx)
    }
}

vectorised_fn! {
    fn local_backward(local: &Local, x: &[f32], probs: &[f32], dout: &[f32], dx: &mut [f32]) {
        let (width, head, window) = (local.width, local.head, local.window);
        let scale = (head as f32).powf(-0.5);
        let heads = width / head;
        let slots = local.slots();
        let mut ds = vec![0.0f32; slots];
        // The keys of the current window, per head and channel across the slots (`heads × head × slots`;
        // padding slots zero), which every query of the window shares.
        let mut keys_t = vec![0.0f32; width * slots];
        // dL/dq of the current query, added to its row after its keys (one of which is itself).
        let mut dq = vec![0.0f32; head];
        dx.fill(0.0);
        for q in 0..x.len() / width {
            if q % window == 0 {
                transpose_keys(x, q, local, &mut keys_t);
            }
            for hi in 0..heads {
                let h0 = hi * head;
                let p = &probs[(q * heads + hi) * slots..][..slots];
                let dq_out = &dout[q * width + h0..][..head];
                let xq = &x[q * width + h0..][..head];
                dots_across(dq_out, &keys_t[h0 * slots..][..head * slots], &mut ds);
                let mut weighted = 0.0f32;
                for (slot, d) in ds.iter_mut().enumerate() {
                    if local.key(q, slot).is_none() {
                        *d = 0.0;
                    }
                    weighted += p[slot] * *d;
                }
                for (slot, d) in ds.iter_mut().enumerate() {
                    *d = p[slot] * (*d - weighted) * scale;
                }
                dq.fill(0.0);
                for (slot, &dsv) in ds.iter().enumerate() {
                    let Some(k) = local.key(q, slot) else { continue };
                    let pv = p[slot];
                    let xk = &x[k * width + h0..][..head];
                    dq.iter_mut().zip(xk).for_each(|(a, &b)| *a += dsv * b);
                    let dk = &mut dx[k * width + h0..][..head];
                    dk.iter_mut().zip(xq).zip(dq_out).for_each(|((d, &a), &g)| *d += dsv * a + pv * g);
                }
                dx[q * width + h0..][..head].iter_mut().zip(&dq).for_each(|(d, &a)| *d += a);
            }
        }
    }
}

/// The key rows of the window of query `q` (the previous window's frames, then its own) into `keys_t`
/// as `heads × head × slots`: channel c of head h for slot s at `(h·head + c)·slots + s`; slots before
/// frame 0 are zero.
#[inline(always)]
fn transpose_keys(x: &[f32], q: usize, local: &Local, keys_t: &mut [f32]) {
    let slots = local.slots();
    let frames = x.len() / local.width;
    let first = (q / local.window * local.window) as isize - local.window as isize;
    for slot in 0..slots {
        let frame = first + slot as isize;
        let row =
            (0..frames as isize).contains(&frame).then(|| &x[frame as usize * local.width..][..local.width]);
        for (c, column) in keys_t.chunks_exact_mut(slots).enumerate() {
            column[slot] = row.map_or(0.0, |r| r[c]);
        }
    }
}

/// `dots[s] = Σ_c a[c]·keys_t[c·slots + s]` for every slot s, each sum in channel order from −0 with its
/// products rounded, as `Iterator::sum` of the products gives it, but all slots in step, so that the loop
/// runs across them in vectors instead of down one sum's chain of dependent adds.
#[inline(always)]
fn dots_across(a: &[f32], keys_t: &[f32], dots: &mut [f32]) {
    dots.fill(-0.0);
    for (&g, row) in a.iter().zip(keys_t.chunks_exact(dots.len())) {
        dots.iter_mut().zip(row).for_each(|(d, &x)| *d += g * x);
    }
}

/// Backward of [`model::attention::self_attention`]: `dqkv` (overwritten, `tokens × 3·width`) from `dout`;
/// `scratch` holds `tokens²` values.
pub fn self_attention_backward(
    qkv: &[f32],
    probs: &[f32],
    dout: &[f32],
    dqkv: &mut [f32],
    scratch: &mut [f32],
    width: usize,
    heads: usize,
) {
    let tokens = qkv.len() / (3 * width);
    let head = width / heads;
    let scale = (head as f32).powf(-0.5);
    let rs = 3 * width;
    for (h, p) in probs.chunks_exact(tokens * tokens).enumerate() {
        let da = Mat::rows(&dout[h * head..], tokens, head, width);
        // dV = Pᵀ·dA
        let p_t = Mat { data: p, rows: tokens, cols: tokens, rs: 1, cs: tokens };
        matmul(MatMut::rows(&mut dqkv[2 * width + h * head..], tokens, head, rs), p_t, da, false);
        // dP = dA·Vᵀ, then dS = P∘(dP − rowsum(dP∘P))·scale
        let v_t = Mat { data: &qkv[2 * width + h * head..], rows: head, cols: tokens, rs: 1, cs: rs };
        let dp = &mut scratch[..tokens * tokens];
        matmul(MatMut::rows(dp, tokens, tokens, tokens), da, v_t, false);
        for (drow, prow) in dp.chunks_exact_mut(tokens).zip(p.chunks_exact(tokens)) {
            let dot: f32 = drow.iter().zip(prow).map(|(d, p)| d * p).sum();
            drow.iter_mut().zip(prow).for_each(|(d, p)| *d = p * (*d - dot) * scale);
        }
        let ds = Mat::rows(dp, tokens, tokens, tokens);
        let ds_t = Mat { data: dp, rows: tokens, cols: tokens, rs: 1, cs: tokens };
        let k = Mat::rows(&qkv[width + h * head..], tokens, head, rs);
        let q = Mat::rows(&qkv[h * head..], tokens, head, rs);
        // dQ = dS·K, dK = dSᵀ·Q
        matmul(MatMut::rows(&mut dqkv[h * head..], tokens, head, rs), ds, k, false);
        matmul(MatMut::rows(&mut dqkv[width + h * head..], tokens, head, rs), ds_t, q, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: f32) -> Vec<f32> {
        (0..n).map(|i| ((i as f32 + seed) * 0.731).sin()).collect()
    }

    #[test]
    fn dots_across_the_slots_are_the_sums_of_products_bit_for_bit() {
        let (head, slots) = (32, 22);
        let (a, keys_t) = (values(head, 1.0), values(head * slots, 2.0));
        let mut dots = vec![0.0; slots];
        dots_across(&a, &keys_t, &mut dots);
        for (s, dot) in dots.iter().enumerate() {
            let sum: f32 = (0..head).map(|c| a[c] * keys_t[c * slots + s]).sum();
            assert_eq!(dot.to_bits(), sum.to_bits(), "slot {s}");
        }
    }

    #[test]
    fn rotation_transpose_undoes_it_and_forward_matches_model() {
        let inv = model::rotary_inv_freq(4);
        let x = values(24, 1.0);
        let mut ours = x.clone();
        rotate(&mut ours, 8, 4, &inv, 3, 1.0);
        let mut theirs = x.clone();
        model::attention::rotary(&mut theirs, 8, 4, &inv, 3);
        assert_eq!(ours, theirs);
        rotate(&mut ours, 8, 4, &inv, 3, -1.0);
        assert!(ours.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-6));
    }

    #[test]
    fn local_forward_matches_model_and_backward_matches_differences() {
        let local = Local { width: 4, head: 2, window: 3 };
        let frames = 6;
        let x = values(frames * 4, 0.3);
        let mut out = vec![0.0; x.len()];
        let mut probs = vec![0.0; frames * 2 * local.slots()];
        local.forward(&x, &mut out, &mut probs);
        let mut want = vec![0.0; x.len()];
        model::attention::local_attention(&x, &mut want, 4, 2, 3, &[true; 6]);
        assert_eq!(out, want);
        let weights = values(x.len(), 9.0);
        let mut dx = vec![0.0; x.len()];
        local.backward(&x, &probs, &weights, &mut dx);
        let loss = |x: &[f32]| {
            let mut o = vec![0.0; x.len()];
            let mut p = vec![0.0; frames * 2 * local.slots()];
            local.forward(x, &mut o, &mut p);
            o.iter().zip(&weights).map(|(a, b)| (*a as f64) * (*b as f64)).sum::<f64>()
        };
        for i in 0..x.len() {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i] += 1e-3;
            minus[i] -= 1e-3;
            let fd = (loss(&plus) - loss(&minus)) / 2e-3;
            assert!((fd - dx[i] as f64).abs() < 1e-3, "x[{i}]: {fd} vs {}", dx[i]);
        }
    }
}
