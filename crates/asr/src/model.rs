//! The Whisper network (Hugging Face's `WhisperForConditionalGeneration`, inference only) on the shared
//! CPU kernels: a convolutional stem and pre-LayerNorm transformer encoder over 30 s of log-mel
//! features, and a decoder with self-attention (cached keys and values) and cross-attention whose
//! logits are tied to the token embedding.
//!
//! Shapes: features `n_mels × 3000` (channel-major, as [`LogMel`]); everything after the stem is
//! time-major, `rows × d_model`.

use crate::config::WhisperConfig;
use crate::mel::LogMel;
use crate::{Error, Result};
use audio::layers::{gelu, softmax, LayerNorm, Linear, Mat};
use audio::tensors::{Naming, TensorMap, TensorSource};
use kernels::matmul;
use rayon::prelude::*;
use std::path::Path;

/// Whisper checkpoints' names: `model.` dropped (a bare `WhisperModel`'s names are the same).
pub const NAMING: Naming =
    Naming { network: "Whisper", canonical: |n| n.strip_prefix("model.").unwrap_or(n).to_string() };

/// Multi-head attention (`q`, `v` and `out` with biases, `k` without).
#[derive(Debug, Clone)]
struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    heads: usize,
}

/// One transformer block; the decoder's have cross-attention.
#[derive(Debug, Clone)]
struct Block {
    attn_ln: LayerNorm,
    attn: Attention,
    cross: Option<(LayerNorm, Attention)>,
    mlp_ln: LayerNorm,
    fc1: Linear,
    fc2: Linear,
}

/// A loaded Whisper.
#[derive(Debug, Clone)]
pub struct Whisper {
    pub config: WhisperConfig,
    /// `d × (n_mels·3)` and `d × (d·3)`: the kernel-3 convolutions as products over their im2col rows.
    conv1: Linear,
    conv2: Linear,
    encoder_positions: Mat,
    encoder: Vec<Block>,
    encoder_ln: LayerNorm,
    /// The token embedding, `vocab × d`, also the output projection.
    tokens: Linear,
    decoder_positions: Mat,
    decoder: Vec<Block>,
    decoder_ln: LayerNorm,
}

/// Keys and values a decoding pass keeps, per layer: the cross-attention's (from the audio; the keys
/// transposed, `d × positions`, so that one query row reads them in place) and the self-attention's of
/// the tokens so far (`rows × d`).
#[derive(Debug, Clone)]
pub struct DecoderState {
    cross: Vec<(Mat, Mat)>,
    past: Vec<(Mat, Mat)>,
}

impl DecoderState {
    /// Tokens decoded so far.
    pub fn len(&self) -> usize {
        self.past.first().map_or(0, |(k, _)| k.rows)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Whisper {
    /// Loads `model.safetensors` of the structure `config`; every tensor must be used.
    pub fn load(weights: &Path, config: WhisperConfig) -> Result<Self> {
        let mut t = TensorMap::from_safetensors(weights, NAMING)?;
        let model = Self::from_tensors(&mut t, config)?;
        let leftover: Vec<String> = t.leftover().into_iter().filter(|n| n != "proj_out.weight").collect();
        if !leftover.is_empty() {
            return Err(Error::model(
                weights,
                format!("tensors this Whisper does not use: {}", leftover.join(", ")),
            ));
        }
        Ok(model)
    }

    /// Pseudo-random weights of `config`'s shapes (benchmarks: the cost of a size, not its words).
    pub fn random(config: WhisperConfig, seed: u64) -> Result<Self> {
        Self::from_tensors(&mut audio::tensors::RandomTensors::new(seed), config)
    }

    fn from_tensors(t: &mut dyn TensorSource, config: WhisperConfig) -> Result<Self> {
        let c = &config;
        let d = c.d_model;
        let linear =
            |t: &mut dyn TensorSource, name: &str, out: usize, inp: usize, bias: bool| -> Result<Linear> {
                let w = t.take(&format!("{name}.weight"), &[out, inp])?;
                let b = if bias { Some(t.take(&format!("{name}.bias"), &[out])?) } else { None };
                Ok(Linear::new(Mat { rows: out, cols: inp, data: w }, b))
            };
        let conv = |t: &mut dyn TensorSource, name: &str, inp: usize| -> Result<Linear> {
            let w = t.take(&format!("{name}.weight"), &[d, inp, 3])?;
            Ok(Linear::new(
                Mat { rows: d, cols: inp * 3, data: w },
                Some(t.take(&format!("{name}.bias"), &[d])?),
            ))
        };
        let norm = |t: &mut dyn TensorSource, name: &str| -> Result<LayerNorm> {
            Ok(LayerNorm {
                weight: t.take(&format!("{name}.weight"), &[d])?,
                bias: t.take(&format!("{name}.bias"), &[d])?,
                eps: 1e-5,
            })
        };
        let attention = |t: &mut dyn TensorSource, name: &str, heads: usize| -> Result<Attention> {
            Ok(Attention {
                q: linear(t, &format!("{name}.q_proj"), d, d, true)?,
                k: linear(t, &format!("{name}.k_proj"), d, d, false)?,
                v: linear(t, &format!("{name}.v_proj"), d, d, true)?,
                out: linear(t, &format!("{name}.out_proj"), d, d, true)?,
                heads,
            })
        };
        let block =
            |t: &mut dyn TensorSource, name: &str, heads: usize, ffn: usize, cross: bool| -> Result<Block> {
                Ok(Block {
                    attn_ln: norm(t, &format!("{name}.self_attn_layer_norm"))?,
                    attn: attention(t, &format!("{name}.self_attn"), heads)?,
                    cross: if cross {
                        Some((
                            norm(t, &format!("{name}.encoder_attn_layer_norm"))?,
                            attention(t, &format!("{name}.encoder_attn"), heads)?,
                        ))
                    } else {
                        None
                    },
                    mlp_ln: norm(t, &format!("{name}.final_layer_norm"))?,
                    fc1: linear(t, &format!("{name}.fc1"), ffn, d, true)?,
                    fc2: linear(t, &format!("{name}.fc2"), d, ffn, true)?,
                })
            };
        let table = |t: &mut dyn TensorSource, name: &str, rows: usize| -> Result<Mat> {
            Ok(Mat { rows, cols: d, data: t.take(name, &[rows, d])? })
        };
        Ok(Self {
            conv1: conv(t, "encoder.conv1", c.num_mel_bins)?,
            conv2: conv(t, "encoder.conv2", d)?,
            encoder_positions: table(t, "encoder.embed_positions.weight", c.max_source_positions)?,
            encoder: (0..c.encoder_layers)
                .map(|i| {
                    block(
                        t,
                        &format!("encoder.layers.{i}"),
                        c.encoder_attention_heads,
                        c.encoder_ffn_dim,
                        false,
                    )
                })
                .collect::<Result<_>>()?,
            encoder_ln: norm(t, "encoder.layer_norm")?,
            tokens: Linear::new(table(t, "decoder.embed_tokens.weight", c.vocab_size)?, None),
            decoder_positions: table(t, "decoder.embed_positions.weight", c.max_target_positions)?,
            decoder: (0..c.decoder_layers)
                .map(|i| {
                    block(
                        t,
                        &format!("decoder.layers.{i}"),
                        c.decoder_attention_heads,
                        c.decoder_ffn_dim,
                        true,
                    )
                })
                .collect::<Result<_>>()?,
            decoder_ln: norm(t, "decoder.layer_norm")?,
            config,
        })
    }

    /// Feature frames of one window (3000: twice the encoder's positions).
    pub fn window_frames(&self) -> usize {
        2 * self.config.max_source_positions
    }

    /// The encoder's output for one window of features (`n_mels × window_frames`): `positions × d`.
    pub fn encode(&self, mel: &LogMel) -> Result<Mat> {
        let frames = self.window_frames();
        if mel.n_mels != self.config.num_mel_bins || mel.frames != frames {
            return Err(Error::Input {
                what: format!(
                    "the encoder takes {} mel bands × {frames} frames, not {} × {}",
                    self.config.num_mel_bins, mel.n_mels, mel.frames
                ),
            });
        }
        let stem1 = im2col(mel.n_mels, frames, 1, |c, t| mel.data[c * frames + t]);
        let mut x = self.conv1.forward(&stem1);
        gelu(&mut x.data);
        let d = self.config.d_model;
        let stem2 = im2col(d, frames, 2, |c, t| x.data[t * d + c]);
        let mut h = self.conv2.forward(&stem2);
        gelu(&mut h.data);
        h.data.iter_mut().zip(&self.encoder_positions.data).for_each(|(v, p)| *v += p);
        for block in &self.encoder {
            block.forward(&mut h, None, None);
        }
        self.encoder_ln.forward_inplace(&mut h);
        Ok(h)
    }

    /// A fresh decoding pass over the encoder's output.
    pub fn start(&self, audio: &Mat) -> DecoderState {
        let cross = self
            .decoder
            .iter()
            .map(|b| {
                let (_, attn) = b.cross.as_ref().expect("decoder blocks have cross-attention");
                (transpose(&attn.k.forward(audio)), attn.v.forward(audio))
            })
            .collect();
        let past = self
            .decoder
            .iter()
            .map(|_| (Mat::zeros(0, self.config.d_model), Mat::zeros(0, self.config.d_model)))
            .collect();
        DecoderState { cross, past }
    }

    /// Feeds `tokens` after those already in `state`: their logits, `tokens × vocab`. With `heads`
    /// (`[layer, head]` pairs), also those heads' cross-attention logits (before the softmax), each
    /// `tokens × positions`.
    pub fn decode(
        &self,
        state: &mut DecoderState,
        tokens: &[u32],
        heads: &[[usize; 2]],
    ) -> Result<(Mat, Vec<Mat>)> {
        let (d, offset) = (self.config.d_model, state.len());
        if offset + tokens.len() > self.config.max_target_positions {
            return Err(Error::Input {
                what: format!(
                    "{} tokens exceed the decoder's {} positions",
                    offset + tokens.len(),
                    self.config.max_target_positions
                ),
            });
        }
        let mut h = Mat::zeros(tokens.len(), d);
        for (r, &tok) in tokens.iter().enumerate() {
            let emb = self.tokens.weight.mat.data.get(tok as usize * d..(tok as usize + 1) * d).ok_or_else(
                || Error::Input {
                    what: format!("token {tok} is outside the vocabulary of {}", self.config.vocab_size),
                },
            )?;
            let pos = self.decoder_positions.row(offset + r);
            h.data[r * d..(r + 1) * d].iter_mut().zip(emb.iter().zip(pos)).for_each(|(v, (e, p))| *v = e + p);
        }
        let mut qk = Vec::with_capacity(heads.len());
        for (l, block) in self.decoder.iter().enumerate() {
            let wanted: Vec<usize> = heads.iter().filter(|[hl, _]| *hl == l).map(|&[_, hh]| hh).collect();
            let (cross_k, cross_v) = &state.cross[l];
            let captured =
                block.forward(&mut h, Some((&mut state.past[l], offset)), Some((cross_k, cross_v, &wanted)));
            qk.extend(captured);
        }
        self.decoder_ln.forward_inplace(&mut h);
        Ok((self.tokens.forward(&h), qk))
    }
}

fn transpose(m: &Mat) -> Mat {
    let mut t = Mat::zeros(m.cols, m.rows);
    for (r, row) in m.data.chunks_exact(m.cols.max(1)).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            t.data[c * m.rows + r] = v;
        }
    }
    t
}

/// Keys of an attention: one row per position, or transposed (one row per channel).
#[derive(Clone, Copy)]
enum Keys<'a> {
    Rows(&'a Mat),
    Transposed(&'a Mat),
}

impl Keys<'_> {
    fn positions(&self) -> usize {
        match self {
            Keys::Rows(k) => k.rows,
            Keys::Transposed(k) => k.cols,
        }
    }

    /// Head `head`'s keys as the right operand of `q kᵀ`: `hd × positions`.
    fn head(&self, head: usize, hd: usize) -> kernels::Mat<'_> {
        match *self {
            Keys::Rows(k) => kernels::Mat::rows(&k.data[head * hd..], k.rows, hd, k.cols).t(),
            Keys::Transposed(k) => kernels::Mat::rows(&k.data[head * hd * k.cols..], hd, k.cols, k.cols),
        }
    }
}

/// The rows of a kernel-3, padding-1 convolution's products: row `t` holds input frames
/// `stride·t − 1 ..= stride·t + 1` of every channel, channel-major (`c·3 + k`), zero outside.
fn im2col(channels: usize, frames: usize, stride: usize, at: impl Fn(usize, usize) -> f32 + Sync) -> Mat {
    let out_frames = (frames - 1) / stride + 1;
    let mut m = Mat::zeros(out_frames, channels * 3);
    m.data.par_chunks_mut(channels * 3).enumerate().for_each(|(t, row)| {
        for c in 0..channels {
            for k in 0..3 {
                let src = (stride * t + k).checked_sub(1).filter(|&s| s < frames);
                row[c * 3 + k] = src.map_or(0.0, |s| at(c, s));
            }
        }
    });
    m
}

impl Block {
    /// Pre-norm residual block on `h` (rows × d). `past`: the self-attention's cache and the position
    /// of `h`'s first row (decoder: causal). `cross`: the audio's keys, values, and the heads whose
    /// cross-attention logits to return.
    fn forward(
        &self,
        h: &mut Mat,
        past: Option<(&mut (Mat, Mat), usize)>,
        cross: Option<(&Mat, &Mat, &[usize])>,
    ) -> Vec<Mat> {
        let x = self.attn_ln.forward(h);
        let q = self.attn.q.forward(&x);
        let (k, v) = (self.attn.k.forward(&x), self.attn.v.forward(&x));
        let context = match past {
            Some((cache, offset)) => {
                append(&mut cache.0, &k);
                append(&mut cache.1, &v);
                self.attn.attend(&q, Keys::Rows(&cache.0), &cache.1, Some(offset), &[]).0
            }
            None => self.attn.attend(&q, Keys::Rows(&k), &v, None, &[]).0,
        };
        add(h, &self.attn.out.forward(&context));
        let mut captured = Vec::new();
        if let (Some((ln, attn)), Some((ck, cv, wanted))) = (&self.cross, cross) {
            let q = attn.q.forward(&ln.forward(h));
            let (context, qk) = attn.attend(&q, Keys::Transposed(ck), cv, None, wanted);
            add(h, &attn.out.forward(&context));
            captured = qk;
        }
        let mut hidden = self.fc1.forward(&self.mlp_ln.forward(h));
        gelu(&mut hidden.data);
        add(h, &self.fc2.forward(&hidden));
        captured
    }
}

impl Attention {
    /// `softmax(q kᵀ / √head_dim) v` per head: `q` (n × d), `k` and `v` (m positions). `causal`: query row `i`
    /// is at position `offset + i` and sees keys `0 ..= offset + i`. Returns the context (n × d) and the
    /// scaled logits (before the mask and softmax) of the heads in `keep`, in head order.
    fn attend(
        &self,
        q: &Mat,
        k: Keys<'_>,
        v: &Mat,
        causal: Option<usize>,
        keep: &[usize],
    ) -> (Mat, Vec<Mat>) {
        let (n, m, d) = (q.rows, k.positions(), q.cols);
        let hd = d / self.heads;
        let scale = (hd as f32).powf(-0.5);
        let per_head: Vec<(Mat, Option<Mat>)> = (0..self.heads)
            .into_par_iter()
            .map(|head| {
                let mut logits = Mat::zeros(n, m);
                let q_head = kernels::Mat::rows(&q.data[head * hd..], n, hd, d);
                matmul(logits.view_mut(), q_head, k.head(head, hd), false);
                logits.data.iter_mut().for_each(|v| *v *= scale);
                let kept = keep.contains(&head).then(|| logits.clone());
                for (i, row) in logits.data.chunks_exact_mut(m.max(1)).enumerate() {
                    if let Some(offset) = causal {
                        row.iter_mut().skip(offset + i + 1).for_each(|v| *v = f32::NEG_INFINITY);
                    }
                    softmax(row);
                }
                let mut out = Mat::zeros(n, hd);
                matmul(
                    out.view_mut(),
                    logits.view(),
                    kernels::Mat::rows(&v.data[head * hd..], m, hd, d),
                    false,
                );
                (out, kept)
            })
            .collect();
        let mut context = Mat::zeros(n, d);
        let mut kept = Vec::new();
        for (head, (out, logits)) in per_head.into_iter().enumerate() {
            for r in 0..n {
                context.data[r * d + head * hd..][..hd].copy_from_slice(out.row(r));
            }
            kept.extend(logits);
        }
        (context, kept)
    }
}

fn append(cache: &mut Mat, rows: &Mat) {
    cache.data.extend_from_slice(&rows.data);
    cache.rows += rows.rows;
}

fn add(h: &mut Mat, x: &Mat) {
    h.data.iter_mut().zip(&x.data).for_each(|(a, b)| *a += b);
}
