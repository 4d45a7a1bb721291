//! The denoiser G(x_t, t, c) → x̂0 of PEERS.md §A.4, batched, without autodiff, on reused buffers.

use crate::attention::{local_attention, rotary, self_attention};
use crate::kernels::{layer_norm, silu, Mat, MatMut};
use crate::team;
use crate::view::View;
use crate::weights::{Linear, Weights};
use crate::{Error, ModelConfig, Result};

/// One batch of network inputs, in the peers' layouts (C order), each a [`View`] that carries its
/// dimensions. `B` = batch, `F` = frames; the network checks them against its configuration
/// ([`Denoiser::check`]).
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    /// Noisy motion x_t, `[B, features, 1, F]`.
    pub x: View<'a, f32, 4>,
    /// Diffusion timestep per sample, `[B]` (0-based, below the timestep table size).
    pub t: View<'a, i64, 1>,
    /// Seed motion, `[B, features, 1, seed_frames]`.
    pub seed: View<'a, f32, 4>,
    /// Emotion weights, `[B, emotions]`.
    pub style: View<'a, f32, 2>,
    /// Audio features, `[B, F, audio_dim]`.
    pub audio: View<'a, f32, 3>,
    /// Word vectors, `[B, F, text_dim]`; required by text variants, rejected by `dsg`.
    pub text: Option<View<'a, f32, 3>>,
    /// Local-attention key mask, `[B, F]`, true = keep; `None` = all true (as at inference).
    pub mask_local: Option<View<'a, bool, 2>>,
}

impl<'a> Inputs<'a> {
    /// `B`, from x_t.
    pub fn batch(&self) -> usize {
        self.x.dims()[0]
    }

    /// `F`, from x_t.
    pub fn frames(&self) -> usize {
        self.x.dims()[3]
    }

    /// Sample `s` of the batch as a batch of one.
    fn sample(&self, s: usize) -> Inputs<'a> {
        Inputs {
            x: self.x.item(s),
            t: self.t.item(s),
            seed: self.seed.item(s),
            style: self.style.item(s),
            audio: self.audio.item(s),
            text: self.text.map(|v| v.item(s)),
            mask_local: self.mask_local.map(|v| v.item(s)),
        }
    }
}

/// Scratch buffers of one forward pass, reused between diffusion steps (allocated for the largest
/// batch and frame count seen).
#[derive(Default)]
pub struct Workspace {
    cond: Vec<f32>,
    tmp: Vec<f32>,
    fused: Vec<f32>,
    local: Vec<f32>,
    h: Vec<f32>,
    qkv: Vec<f32>,
    attn: Vec<f32>,
    ff: Vec<f32>,
    /// Self-attention probabilities, `(heads, tokens, tokens)`.
    probs: Vec<f32>,
    seed_memo: SeedMemo,
    /// A split batch's shared frame inputs ([`Denoiser::frame_inputs`] of its first sample).
    shared_frames: Vec<f32>,
    /// One workspace per sample where a batch is split across threads.
    samples: Vec<Workspace>,
}

/// The seed embedding `seed·W_seed + b` last computed in a workspace, with what it was computed from.
/// Every diffusion step of a window has the same seed, and its product is a matrix-vector one that
/// streams the whole weight (7 MB at the published size) for one row: done once per window instead
/// of once per step, with the same bits.
#[derive(Default)]
struct SeedMemo {
    /// [`Denoiser::id`] of the network (0: none yet).
    network: u64,
    seed: Vec<f32>,
    embedding: Vec<f32>,
}

impl SeedMemo {
    /// The embedding of `seed` on `network` into `dst`: the kept one, or `compute`d and kept.
    fn embed(&mut self, network: u64, seed: &[f32], dst: &mut [f32], compute: impl FnOnce(&mut [f32])) {
        if self.network == network && same_bits(&self.seed, seed) {
            dst.copy_from_slice(&self.embedding);
            return;
        }
        compute(dst);
        self.network = network;
        self.seed = seed.to_vec();
        self.embedding = dst.to_vec();
    }
}

fn grow(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if v.len() < n {
        v.resize(n, 0.0);
    }
    &mut v[..n]
}

/// The network: weights plus the forward pass.
pub struct Denoiser {
    /// Packed for inference by [`Denoiser::new`]: the products read each Linear's panels, so a weight
    /// changed here afterwards must be packed again ([`Weights::pack`]), and a [`Workspace`] used
    /// before must not be used again (it keeps the seed embedding of the old weights).
    pub weights: Weights,
    /// Unique in the process: what a workspace's seed embedding is kept for.
    id: u64,
}

impl Denoiser {
    /// The network for inference: packs the weights ([`Weights::pack`]).
    pub fn new(mut weights: Weights) -> Self {
        static NETWORKS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        weights.pack();
        Self { weights, id: NETWORKS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) }
    }

    /// Checks every input's length and value ranges against the configuration.
    pub fn check(&self, inp: &Inputs<'_>) -> Result<()> {
        check_inputs(&self.weights.config, inp)
    }

    /// x̂0 for each sample into `out` `(B, features, 1, F)`. Samples with `uncond[b]` get the null
    /// condition c∅ (emotion embedding and seed zeroed, PEERS.md §A.3 `force_mask`).
    pub fn forward(
        &self,
        inp: &Inputs<'_>,
        uncond: &[bool],
        ws: &mut Workspace,
        out: &mut [f32],
    ) -> Result<()> {
        self.check(inp)?;
        if uncond.len() != inp.batch() {
            return Err(Error::input(
                "uncond",
                format!("{} flags for a batch of {}", uncond.len(), inp.batch()),
            ));
        }
        if out.len() != inp.x.data().len() {
            let message = format!("{} values, expected {}", out.len(), inp.x.data().len());
            return Err(Error::input("out", message));
        }
        if inp.batch() > 1 {
            return self.forward_split(inp, uncond, ws, out);
        }
        team::run(rayon::current_num_threads(), || self.forward_batch(inp, uncond, ws, out, None));
        Ok(())
    }

    /// A batch as one serial pass per sample, the samples spread over a team of threads, which scales
    /// without the synchronisation of splitting every product (the guidance pair is the common batch
    /// of two). Samples that differ only in their conditions (the guidance pair again) share their
    /// frames' input products, computed once by the whole team.
    fn forward_split(
        &self,
        inp: &Inputs<'_>,
        uncond: &[bool],
        ws: &mut Workspace,
        out: &mut [f32],
    ) -> Result<()> {
        ws.samples.resize_with(inp.batch(), Workspace::default);
        let per_sample = out.len() / inp.batch();
        let mut samples: Vec<_> = out.chunks_mut(per_sample).zip(ws.samples.iter_mut()).collect();
        let shared_frames = &mut ws.shared_frames;
        let threads = rayon::current_num_threads().min(inp.batch());
        team::run(threads, || {
            let shared = same_frames(inp).then(|| {
                let one = inp.sample(0);
                let rows = grow(shared_frames, one.frames() * self.weights.fuse.d_in);
                self.frame_inputs(&one, rows);
                &*rows
            });
            // Each pass's own regions run serially: it is a task of the team.
            team::for_each_mut(&mut samples, |s, (o, w)| {
                self.forward_batch(&inp.sample(s), &uncond[s..s + 1], w, o, shared)
            })
        });
        Ok(())
    }

    /// The pass over checked inputs, given their [`Self::frame_inputs`] or not.
    fn forward_batch(
        &self,
        inp: &Inputs<'_>,
        uncond: &[bool],
        ws: &mut Workspace,
        out: &mut [f32],
        frame_inputs: Option<&[f32]>,
    ) {
        let n = &self.weights.config.network;
        let (b, f, d) = (inp.batch(), inp.frames(), n.latent);
        let tokens = f + 1;
        self.condition(inp, uncond, ws);
        self.fused_input(inp, ws, frame_inputs);
        let w = &self.weights;
        let head = d / n.local_heads;
        let local = grow(&mut ws.local, b * f * d);
        let fused_width = w.fuse.d_in;
        w.fuse.apply(Mat::rows(&ws.fused, b * f, fused_width, fused_width), MatMut::rows(local, b * f, d, d));
        let h = grow(&mut ws.h, b * tokens * d);
        let all_true = vec![true; f];
        for s in 0..b {
            let mask = inp.mask_local.map_or(&all_true[..], |m| m.item(s).data());
            let frames_in = &mut local[s * f * d..(s + 1) * f * d];
            rotary(frames_in, d, head, &w.inv_freq, 0);
            let seq = &mut h[s * tokens * d..(s + 1) * tokens * d];
            seq[..d].copy_from_slice(&ws.cond[s * d..(s + 1) * d]);
            local_attention(frames_in, &mut seq[d..], d, head, n.local_window, mask);
            rotary(&mut seq[d..], d, head, &w.inv_freq, 1);
        }
        for layer in 0..w.layers.len() {
            self.encoder_layer(layer, b, tokens, ws);
        }
        let rows = grow(&mut ws.tmp, f * n.features);
        for s in 0..b {
            let seq = &ws.h[(s * tokens + 1) * d..(s + 1) * tokens * d];
            w.output.apply(Mat::rows(seq, f, d, d), MatMut::rows(rows, f, n.features, n.features));
            // (F, features) rows → the peers' feature-major (features, 1, F).
            let dst = &mut out[s * n.features * f..(s + 1) * n.features * f];
            for (frame, row) in rows.chunks_exact(n.features).enumerate() {
                for (feat, &v) in row.iter().enumerate() {
                    dst[feat * f + frame] = v;
                }
            }
        }
    }

    /// The condition token emb_t + [style ‖ seed] per sample into `ws.cond` `(B, latent)`.
    fn condition(&self, inp: &Inputs<'_>, uncond: &[bool], ws: &mut Workspace) {
        let w = &self.weights;
        let n = &w.config.network;
        let (b, d) = (inp.batch(), n.latent);
        let pe = grow(&mut ws.tmp, 2 * b * d);
        let (pe, hidden) = pe.split_at_mut(b * d);
        for (s, &t) in inp.t.data().iter().enumerate() {
            let t = t as usize;
            pe[s * d..(s + 1) * d].copy_from_slice(&w.timestep_table[t * d..(t + 1) * d]);
        }
        w.time1.apply(Mat::rows(pe, b, d, d), MatMut::rows(hidden, b, d, d));
        silu(hidden);
        let cond = grow(&mut ws.cond, b * d);
        w.time2.apply(Mat::rows(hidden, b, d, d), MatMut::rows(cond, b, d, d));
        let (styles, seed_in) = (w.config.styles(), n.features * n.seed_frames);
        let (style_of, seed_of) = (inp.style.data(), inp.seed.data());
        let mut emb = vec![0.0f32; d];
        for s in 0..b {
            let (style, seed) = emb.split_at_mut(n.style_latent);
            if uncond[s] {
                style.fill(0.0);
                seed.copy_from_slice(&w.seed.b);
            } else {
                let one = |l: &Linear, x: &[f32], dst: &mut [f32], k: usize| {
                    l.apply(Mat::rows(x, 1, k, k), MatMut::rows(dst, 1, l.d_out, l.d_out))
                };
                one(&w.style, &style_of[s * styles..(s + 1) * styles], style, styles);
                let seed_x = &seed_of[s * seed_in..(s + 1) * seed_in];
                ws.seed_memo.embed(self.id, seed_x, seed, |dst| one(&w.seed, seed_x, dst, seed_in));
            }
            cond[s * d..(s + 1) * d].iter_mut().zip(&emb).for_each(|(c, e)| *c += e);
        }
    }

    /// `[cond ‖ x_t·W_in ‖ audio·W_a (+ text·W_t)]` per frame into `ws.fused` `(B·F, 2·latent + audio latent)`;
    /// the columns after the condition copied from `frame_inputs` where given ([`Self::frame_inputs`]
    /// of the same inputs).
    fn fused_input(&self, inp: &Inputs<'_>, ws: &mut Workspace, frame_inputs: Option<&[f32]>) {
        let (b, f, d) = (inp.batch(), inp.frames(), self.weights.config.network.latent);
        let width = self.weights.fuse.d_in;
        let fused = grow(&mut ws.fused, b * f * width);
        match frame_inputs {
            Some(rows) => fused.copy_from_slice(rows),
            None => self.frame_inputs(inp, fused),
        }
        for (s, sample) in fused.chunks_exact_mut(f * width).enumerate() {
            for row in sample.chunks_exact_mut(width) {
                row[..d].copy_from_slice(&ws.cond[s * d..(s + 1) * d]);
            }
        }
    }

    /// `[· ‖ x_t·W_in ‖ audio·W_a (+ text·W_t)]` per frame into `fused` `(B·F, 2·latent + audio latent)`,
    /// the condition's columns left as they are.
    fn frame_inputs(&self, inp: &Inputs<'_>, fused: &mut [f32]) {
        let w = &self.weights;
        let n = &w.config.network;
        let (b, f, d, a) = (inp.batch(), inp.frames(), n.latent, n.audio_latent);
        let width = w.fuse.d_in;
        for s in 0..b {
            let x = inp.x.item(s).data();
            let x_frames = Mat { data: x, rows: f, cols: n.features, rs: 1, cs: f };
            w.input.apply(x_frames, MatMut::rows(&mut fused[s * f * width + d..], f, d, width));
        }
        let rows = b * f;
        let audio_dst = MatMut::rows(&mut fused[2 * d..], rows, a, width);
        w.audio.apply(Mat::rows(inp.audio.data(), rows, w.audio.d_in, w.audio.d_in), audio_dst);
        if let (Some(text_lin), Some(text)) = (&w.text, inp.text) {
            let dst = MatMut::rows(&mut fused[2 * d..], rows, a, width);
            text_lin.apply_add(Mat::rows(text.data(), rows, text_lin.d_in, text_lin.d_in), dst);
        }
    }

    /// One post-norm encoder layer over `ws.h` `(B·tokens, latent)`, in place.
    fn encoder_layer(&self, index: usize, b: usize, tokens: usize, ws: &mut Workspace) {
        let w = &self.weights;
        let n = &w.config.network;
        let l = &w.layers[index];
        let d = n.latent;
        let rows = b * tokens;
        let attn = grow(&mut ws.attn, rows * d);
        if w.config.variant.attends_over_time() {
            let qkv = grow(&mut ws.qkv, rows * 3 * d);
            l.in_proj.apply(Mat::rows(&ws.h, rows, d, d), MatMut::rows(qkv, rows, 3 * d, 3 * d));
            let probs = grow(&mut ws.probs, n.heads * tokens * tokens);
            for s in 0..b {
                let seq = &qkv[s * tokens * 3 * d..(s + 1) * tokens * 3 * d];
                self_attention(seq, &mut attn[s * tokens * d..(s + 1) * tokens * d], probs, d, n.heads);
            }
        } else {
            // One key per query: softmax is 1, so attention returns the token's own value projection.
            l.in_proj.columns(
                Mat::rows(&ws.h, rows, d, d),
                MatMut::rows(attn, rows, d, d),
                2 * d,
                false,
                false,
            );
        }
        let sum = grow(&mut ws.tmp, rows * d);
        residual(sum, &ws.h[..rows * d], &l.out_proj, attn);
        layer_norm(sum, d, &l.norm1.gamma, &l.norm1.beta, n.layer_norm_eps);
        ws.h[..rows * d].copy_from_slice(sum);
        let ff = grow(&mut ws.ff, rows * n.ff);
        l.linear1.apply_gelu(Mat::rows(&ws.h, rows, d, d), MatMut::rows(ff, rows, n.ff, n.ff));
        let sum = &mut ws.tmp[..rows * d];
        residual(sum, &ws.h[..rows * d], &l.linear2, ff);
        layer_norm(sum, d, &l.norm2.gamma, &l.norm2.beta, n.layer_norm_eps);
        ws.h[..rows * d].copy_from_slice(sum);
    }
}

/// [`Denoiser::check`] against a configuration (shared with the GPU network).
pub(crate) fn check_inputs(c: &ModelConfig, inp: &Inputs<'_>) -> Result<()> {
    let n = &c.network;
    let (b, f) = (inp.batch(), inp.frames());
    fn expect<const N: usize>(name: &str, got: [usize; N], want: [usize; N]) -> Result<()> {
        match got == want {
            true => Ok(()),
            false => Err(Error::input(name, format!("dimensions {got:?}, expected {want:?}"))),
        }
    }
    if f == 0 || f % n.local_window != 0 {
        return Err(Error::input(
            "x",
            format!("{f} frames is not a positive multiple of the local window {}", n.local_window),
        ));
    }
    expect("x", inp.x.dims(), [b, n.features, 1, f])?;
    expect("t", inp.t.dims(), [b])?;
    expect("seed", inp.seed.dims(), [b, n.features, 1, n.seed_frames])?;
    expect("style", inp.style.dims(), [b, c.styles()])?;
    expect("audio", inp.audio.dims(), [b, f, c.audio.dim])?;
    match (inp.text, c.variant.has_text()) {
        (Some(text), true) => expect("text", text.dims(), [b, f, c.text.dim])?,
        (None, true) => {
            return Err(Error::input("text", format!("the {} variant needs word vectors", c.variant)))
        }
        (Some(_), false) => return Err(Error::input("text", "the dsg variant has no text input")),
        (None, false) => {}
    }
    if let Some(m) = inp.mask_local {
        expect("mask_local", m.dims(), [b, f])?;
    }
    if let Some(t) = inp.t.data().iter().find(|&&t| t < 0 || t as usize >= n.timestep_table) {
        return Err(Error::input("t", format!("timestep {t} outside 0..{}", n.timestep_table)));
    }
    Ok(())
}

/// Whether `a` and `b` hold the same bits (a NaN equals itself, −0 differs from +0). Compared in
/// chunks, each without an early exit, so that the comparison vectorises.
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len()
        && a.chunks(64)
            .zip(b.chunks(64))
            .all(|(x, y)| x.iter().zip(y).fold(true, |same, (p, q)| same & (p.to_bits() == q.to_bits())))
}

/// Whether every sample has the first one's x_t, audio and words, bit for bit (the guidance pair).
fn same_frames(inp: &Inputs<'_>) -> bool {
    fn same(all: &[f32], batch: usize) -> bool {
        let (first, rest) = all.split_at(all.len() / batch);
        rest.chunks_exact(first.len()).all(|other| same_bits(other, first))
    }
    let b = inp.batch();
    same(inp.x.data(), b) && same(inp.audio.data(), b) && inp.text.is_none_or(|t| same(t.data(), b))
}

/// `sum = x + y·W + b` (the residual branch before a LayerNorm).
fn residual(sum: &mut [f32], x: &[f32], lin: &Linear, y: &[f32]) {
    let rows = x.len() / lin.d_out;
    sum.copy_from_slice(x);
    lin.apply_add(Mat::rows(y, rows, lin.d_in, lin.d_in), MatMut::rows(sum, rows, lin.d_out, lin.d_out));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{init::tests::tiny, Variant};

    /// x̂0 of `net` for a batch of `seeds.len()` samples with one x_t and audio (as a guidance pair: the
    /// second one unconditional), at step `t`.
    fn predict(net: &Denoiser, seeds: &[&[f32]], t: i64, ws: &mut Workspace) -> Vec<f32> {
        let (c, b) = (&net.weights.config, seeds.len());
        let n = &c.network;
        let x: Vec<f32> =
            (0..n.features * n.frames).map(|i| (i as f32 * 0.1).sin()).collect::<Vec<_>>().repeat(b);
        let seed = seeds.concat();
        let style: Vec<f32> = (0..b * c.styles()).map(|i| (i % c.styles() == 2) as u8 as f32).collect();
        let audio = (0..n.frames * c.audio.dim).map(|i| (i as f32 * 0.3).cos()).collect::<Vec<_>>().repeat(b);
        let t = vec![t; b];
        let inp = Inputs {
            x: View::new("x", &x, [b, n.features, 1, n.frames]).unwrap(),
            t: View::new("t", &t, [b]).unwrap(),
            seed: View::new("seed", &seed, [b, n.features, 1, n.seed_frames]).unwrap(),
            style: View::new("style", &style, [b, c.styles()]).unwrap(),
            audio: View::new("audio", &audio, [b, n.frames, c.audio.dim]).unwrap(),
            text: None,
            mask_local: None,
        };
        let uncond: Vec<bool> = (0..b).map(|s| s == 1).collect();
        let mut out = vec![0.0; x.len()];
        net.forward(&inp, &uncond, ws, &mut out).unwrap();
        out
    }

    /// The pair shares its frames' input products and the conditioned sample keeps its seed embedding
    /// between calls: neither may change a bit.
    #[test]
    fn a_workspace_kept_across_steps_seeds_and_networks_gives_what_a_fresh_one_does() {
        let config = tiny(Variant::Dsg);
        let nets = [1, 2].map(|seed| Denoiser::new(Weights::init(config.clone(), seed)));
        let n = &config.network;
        let seed_of =
            |k: f32| -> Vec<f32> { (0..n.features * n.seed_frames).map(|i| (i as f32 * k).sin()).collect() };
        let (one, two) = (seed_of(0.7), seed_of(1.3));
        for batch in [1, 2] {
            let mut kept = Workspace::default();
            let mut previous: Option<Vec<f32>> = None;
            // Each call changes one thing: the step (the seed embedding is reused), the seed, the network.
            for (net, seed, t) in [(0, &one, 3), (0, &one, 900), (0, &two, 900), (1, &two, 900)] {
                let seeds = vec![&seed[..]; batch];
                let got = predict(&nets[net], &seeds, t, &mut kept);
                let fresh = predict(&nets[net], &seeds, t, &mut Workspace::default());
                let alone = predict(&nets[net], &seeds[..1], t, &mut Workspace::default());
                let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&fresh), "batch {batch}, net {net}, t {t}");
                assert_eq!(bits(&got[..alone.len()]), bits(&alone), "batch {batch}: the pair's first sample");
                assert_ne!(
                    previous.as_ref(),
                    Some(&got),
                    "the change made no difference: the test proves nothing"
                );
                previous = Some(got);
            }
        }
    }
}
