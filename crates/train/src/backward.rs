//! The backward pass: from dL/dx̂0 to the gradient of every trainable parameter, over a [`Tape`].
//!
//! Gradients live in a [`Weights`]-shaped value (see [`crate::params`]); the timestep table and the
//! rotary frequencies are buffers and get none. Weight gradients are single products over all rows
//! of the batch (`dW = Xᵀ·dY`, K = rows), so no reduction depends on the thread count.

use crate::attention::{rotate, self_attention_backward, Local};
use crate::ops::{add_column_sums, gelu_back, grow, layer_norm_back, linear_back, linear_grad, silu_back};
use crate::params::zero;
use crate::tape::Tape;
use model::kernels::{Mat, MatMut};
use model::team;
use model::{Batch, Weights};

/// Scratch buffers of the backward pass, reused from batch to batch.
#[derive(Default)]
pub struct Scratch {
    dh: Vec<f32>,
    ds: Vec<f32>,
    dmid: Vec<f32>,
    dff: Vec<f32>,
    dattn: Vec<f32>,
    dqkv: Vec<f32>,
    dprobs: Vec<f32>,
    dlocal: Vec<f32>,
    dfused: Vec<f32>,
    dcond: Vec<f32>,
    dsmall: Vec<f32>,
    /// dL/dx̂0 with a zero row at each condition token, `(B·tokens, features)`.
    dy: Vec<f32>,
}

/// Writes into `grads` the gradient of the loss whose derivative with respect to x̂0 is `d_out`
/// `(B, F, features)`, for the forward pass recorded in `tape` on `batch`.
pub fn backward(
    w: &Weights,
    batch: &Batch<'_>,
    tape: &Tape,
    d_out: &[f32],
    grads: &mut Weights,
    sc: &mut Scratch,
) {
    let n = &w.config.network;
    let (b, f, d) = (tape.batch, n.frames, n.latent);
    let tokens = f + 1;
    let rows = b * tokens;
    zero(grads);
    // Output projection, over every token row of the last layer with a zero dL/dx̂0 in each condition
    // token's row: dW, db and dh are the frame rows' alone (bit for bit), in one product each rather
    // than one per sample (whose 88-row products ran at half the tiles' speed).
    let per = n.features;
    let dy = grow(&mut sc.dy, rows * per);
    team::for_each_chunk_mut(dy, tokens * per, |s, dy| {
        dy[..per].fill(0.0);
        dy[per..].copy_from_slice(&d_out[s * f * per..(s + 1) * f * per]);
    });
    let dy = Mat::rows(dy, rows, per, per);
    linear_grad(Mat::rows(&tape.hidden[n.layers], rows, d, d), dy, &mut grads.output);
    let dh = grow(&mut sc.dh, rows * d);
    linear_back(&w.output, dy, MatMut::rows(dh, rows, d, d), false);
    for l in (0..n.layers).rev() {
        encoder_layer_back(w, tape, l, rows, grads, sc);
    }
    local_back(w, tape, sc);
    fused_back(w, batch, tape, grads, sc);
    condition_back(w, batch, tape, grads, sc);
}

/// One encoder layer: `sc.dh` holds dL/d(output) on entry and dL/d(input) on exit.
fn encoder_layer_back(
    w: &Weights,
    tape: &Tape,
    l: usize,
    rows: usize,
    grads: &mut Weights,
    sc: &mut Scratch,
) {
    let n = &w.config.network;
    let (d, ff) = (n.latent, n.ff);
    let (lw, lt, lg) = (&w.layers[l], &tape.layers[l], &mut grads.layers[l]);
    let h_in = &tape.hidden[l][..rows * d];
    let dh = &mut sc.dh[..rows * d];
    // LayerNorm 2, then the feed-forward branch and its residual.
    let ds = grow(&mut sc.ds, rows * d);
    layer_norm_back(dh, &lt.xhat2[..rows * d], &lt.rstd2[..rows], &lw.norm2, &mut lg.norm2, ds);
    let dff = grow(&mut sc.dff, rows * ff);
    linear_grad(Mat::rows(&lt.ff_act, rows, ff, ff), Mat::rows(ds, rows, d, d), &mut lg.linear2);
    linear_back(&lw.linear2, Mat::rows(ds, rows, d, d), MatMut::rows(dff, rows, ff, ff), false);
    gelu_back(&lt.ff_pre[..rows * ff], dff);
    let dmid = grow(&mut sc.dmid, rows * d);
    dmid.copy_from_slice(ds);
    linear_grad(Mat::rows(&lt.mid, rows, d, d), Mat::rows(dff, rows, ff, ff), &mut lg.linear1);
    linear_back(&lw.linear1, Mat::rows(dff, rows, ff, ff), MatMut::rows(dmid, rows, d, d), true);
    // LayerNorm 1, then the attention branch; the residual carries ds straight to the input.
    layer_norm_back(dmid, &lt.xhat1[..rows * d], &lt.rstd1[..rows], &lw.norm1, &mut lg.norm1, ds);
    let dattn = grow(&mut sc.dattn, rows * d);
    linear_grad(Mat::rows(&lt.attn, rows, d, d), Mat::rows(ds, rows, d, d), &mut lg.out_proj);
    linear_back(&lw.out_proj, Mat::rows(ds, rows, d, d), MatMut::rows(dattn, rows, d, d), false);
    dh.copy_from_slice(ds);
    if w.config.variant.attends_over_time() {
        let tokens = n.frames + 1;
        let dqkv = grow(&mut sc.dqkv, rows * 3 * d);
        let dprobs = grow(&mut sc.dprobs, rows * tokens);
        let mut samples: Vec<_> = dqkv
            .chunks_mut(tokens * 3 * d)
            .zip(lt.qkv.chunks(tokens * 3 * d))
            .zip(lt.probs.chunks(n.heads * tokens * tokens))
            .zip(dattn.chunks(tokens * d).zip(dprobs.chunks_mut(tokens * tokens)))
            .collect();
        team::for_each_mut(&mut samples, |_, (((dqkv, qkv), p), (da, scratch))| {
            self_attention_backward(qkv, p, da, dqkv, scratch, d, n.heads)
        });
        linear_grad(Mat::rows(h_in, rows, d, d), Mat::rows(dqkv, rows, 3 * d, 3 * d), &mut lg.in_proj);
        linear_back(&lw.in_proj, Mat::rows(dqkv, rows, 3 * d, 3 * d), MatMut::rows(dh, rows, d, d), true);
    } else {
        // Only the value projection is used: gradient into its columns of in_proj.
        let (gw, ld) = (&mut lg.in_proj.w, lg.in_proj.ld);
        let dy = Mat::rows(dattn, rows, d, d);
        let dst = MatMut::rows(&mut gw[2 * d..], d, d, ld);
        model::kernels::matmul(dst, crate::ops::transpose(Mat::rows(h_in, rows, d, d)), dy, true);
        add_column_sums(&mut lg.in_proj.b[2 * d..], dy);
        let v_t = Mat { data: &lw.in_proj.w[2 * d..], rows: d, cols: d, rs: 1, cs: lw.in_proj.ld };
        model::kernels::matmul(MatMut::rows(dh, rows, d, d), dy, v_t, true);
    }
}

/// From dL/d(encoder input) in `sc.dh` to dL/d(condition token) in `sc.dcond` and dL/d(local attention
/// input, before rotation) in `sc.dlocal`.
fn local_back(w: &Weights, tape: &Tape, sc: &mut Scratch) {
    let n = &w.config.network;
    let (b, f, d) = (tape.batch, n.frames, n.latent);
    let tokens = f + 1;
    let head = d / n.local_heads;
    let local = Local { width: d, head, window: n.local_window };
    let per_probs = f * n.local_heads * local.slots();
    let dcond = grow(&mut sc.dcond, b * d);
    let dlocal = grow(&mut sc.dlocal, b * f * d);
    let dh = &mut sc.dh[..b * tokens * d];
    let mut samples: Vec<_> =
        dh.chunks_mut(tokens * d).zip(dlocal.chunks_mut(f * d)).zip(dcond.chunks_mut(d)).collect();
    team::for_each_mut(&mut samples, |s, ((dseq, dx), dc)| {
        dc.copy_from_slice(&dseq[..d]);
        let dla = &mut dseq[d..];
        rotate(dla, d, head, &w.inv_freq, 1, -1.0);
        let x = &tape.local_in[s * f * d..(s + 1) * f * d];
        local.backward(x, &tape.local_probs[s * per_probs..(s + 1) * per_probs], dla, dx);
        rotate(dx, d, head, &w.inv_freq, 0, -1.0);
    });
}

/// Through `input_process2` and the three projections it fuses; adds the condition part to `sc.dcond`.
fn fused_back(w: &Weights, batch: &Batch<'_>, tape: &Tape, grads: &mut Weights, sc: &mut Scratch) {
    let n = &w.config.network;
    let (b, f, d) = (tape.batch, n.frames, n.latent);
    let rows = b * f;
    let width = w.fuse.d_in;
    let dlocal = Mat::rows(&sc.dlocal, rows, d, d);
    linear_grad(Mat::rows(&tape.fused, rows, width, width), dlocal, &mut grads.fuse);
    let dfused = grow(&mut sc.dfused, rows * width);
    linear_back(&w.fuse, dlocal, MatMut::rows(dfused, rows, width, width), false);
    for (r, row) in dfused.chunks_exact(width).enumerate() {
        let dc = &mut sc.dcond[(r / f) * d..(r / f + 1) * d];
        dc.iter_mut().zip(&row[..d]).for_each(|(c, v)| *c += v);
    }
    let dx = Mat::rows(&dfused[d..], rows, d, width);
    linear_grad(Mat::rows(batch.x_t, rows, n.features, n.features), dx, &mut grads.input);
    let da = Mat::rows(&dfused[2 * d..], rows, n.audio_latent, width);
    linear_grad(Mat::rows(batch.audio, rows, w.audio.d_in, w.audio.d_in), da, &mut grads.audio);
    if let (Some(g), Some(text)) = (grads.text.as_mut(), batch.text) {
        linear_grad(Mat::rows(text, rows, g.d_in, g.d_in), da, g);
    }
}

/// Through the condition token: the style and seed embeddings (with their dropout) and the time MLP.
fn condition_back(w: &Weights, batch: &Batch<'_>, tape: &Tape, grads: &mut Weights, sc: &mut Scratch) {
    let n = &w.config.network;
    let (b, d, sl) = (tape.batch, n.latent, n.style_latent);
    let dcond = &sc.dcond[..b * d];
    let dstyle = grow(&mut sc.dsmall, b * sl);
    for s in 0..b {
        let keep = if batch.keep_style[s] { 1.0 } else { 0.0 };
        dstyle[s * sl..(s + 1) * sl]
            .iter_mut()
            .zip(&dcond[s * d..s * d + sl])
            .for_each(|(o, c)| *o = keep * c);
    }
    let styles = w.config.styles();
    linear_grad(Mat::rows(batch.style, b, styles, styles), Mat::rows(dstyle, b, sl, sl), &mut grads.style);
    let seed_width = n.features * n.seed_frames;
    let dseed = Mat::rows(&dcond[sl..], b, d - sl, d);
    linear_grad(Mat::rows(&tape.seed_in, b, seed_width, seed_width), dseed, &mut grads.seed);
    let dcond_mat = Mat::rows(dcond, b, d, d);
    linear_grad(Mat::rows(&tape.time_act, b, d, d), dcond_mat, &mut grads.time2);
    let dpre = grow(&mut sc.ds, b * d);
    linear_back(&w.time2, dcond_mat, MatMut::rows(dpre, b, d, d), false);
    silu_back(&tape.time_pre[..b * d], dpre);
    linear_grad(Mat::rows(&tape.pe, b, d, d), Mat::rows(dpre, b, d, d), &mut grads.time1);
}
