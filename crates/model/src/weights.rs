//! The network's parameters as typed structs, built from a checked state dict.
//!
//! Linear weights are stored transposed, `[in, out]` row-major (burn's layout), so that `y = x·W + b`
//! reads both operands row-major.

use crate::checkpoint::keys;
use crate::kernels::Panels;
use crate::{Error, ModelConfig, Result, Tensor, TensorMap};

/// `y = x·w + b` with `w` `[d_in, d_out]` row-major, rows `ld` apart.
#[derive(Debug, Clone)]
pub struct Linear {
    pub d_in: usize,
    pub d_out: usize,
    /// Row stride of `w`: `d_out` plus padding, so that consecutive rows do not map to the same cache
    /// sets (row strides of a multiple of 4 KiB make the unpacked GEMM operand thrash L1).
    pub ld: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
    /// `w` packed by [`Linear::pack`] for the tiled products (inference packs once; training before each
    /// step's forward pass); `None` where it is not.
    pub panels: Option<Panels>,
}

/// Padding of a weight row, in f32 (one cache line).
const ROW_PAD: usize = 16;

impl Linear {
    /// From a PyTorch `[out, in]` weight and its bias.
    fn from_torch(weight: Tensor, bias: Tensor) -> Self {
        let (d_out, d_in) = (weight.shape[0], weight.shape[1]);
        let mut rows = vec![0.0; d_in * d_out];
        for (o, row) in weight.data.chunks_exact(d_in).enumerate() {
            for (i, &v) in row.iter().enumerate() {
                rows[i * d_out + o] = v;
            }
        }
        Self::from_rows(d_in, rows, bias.data)
    }

    /// From `w` `[d_in, d_out]` row-major without padding (burn's layout) and the bias `[d_out]`.
    pub fn from_rows(d_in: usize, w: Vec<f32>, b: Vec<f32>) -> Self {
        let d_out = b.len();
        assert_eq!(w.len(), d_in * d_out, "a [{d_in}, {d_out}] weight");
        let ld = d_out + ROW_PAD;
        let mut padded = vec![0.0; d_in * ld];
        for (dst, src) in padded.chunks_exact_mut(ld).zip(w.chunks_exact(d_out)) {
            dst[..d_out].copy_from_slice(src);
        }
        Self { d_in, d_out, ld, w: padded, b, panels: None }
    }

    /// `w` `[d_in, d_out]` row-major without the row padding.
    pub fn rows(&self) -> Vec<f32> {
        self.w.chunks(self.ld).take(self.d_in).flat_map(|row| &row[..self.d_out]).copied().collect()
    }
}

/// Takes tensors out of a state dict that [`keys::check`] has accepted.
struct Taker(TensorMap);

impl Taker {
    fn tensor(&mut self, key: &str) -> Tensor {
        self.0.remove(key).expect("the key set was checked")
    }
    fn linear(&mut self, name: &str) -> Linear {
        Linear::from_torch(self.tensor(&format!("{name}.weight")), self.tensor(&format!("{name}.bias")))
    }
    fn norm(&mut self, name: &str) -> LayerNorm {
        LayerNorm {
            gamma: self.tensor(&format!("{name}.weight")).data,
            beta: self.tensor(&format!("{name}.bias")).data,
        }
    }
}

/// LayerNorm over the last axis: `gamma`, `beta` of the normalised width.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
}

/// One post-norm `nn.TransformerEncoderLayer`.
#[derive(Debug, Clone)]
pub struct EncoderLayer {
    /// Rows `[q; k; v]` of PyTorch's `in_proj_weight`, i.e. output columns `[q | k | v]` here.
    pub in_proj: Linear,
    pub out_proj: Linear,
    pub linear1: Linear,
    pub linear2: Linear,
    pub norm1: LayerNorm,
    pub norm2: LayerNorm,
}

/// Every parameter and buffer the forward pass uses.
#[derive(Debug, Clone)]
pub struct Weights {
    pub config: ModelConfig,
    /// Audio features → audio latent.
    pub audio: Linear,
    /// Word vectors → audio latent (text variants only).
    pub text: Option<Linear>,
    /// Sinusoidal timestep table, `[timestep_table, latent]` (`embed_timestep.sequence_pos_encoder.pe`).
    pub timestep_table: Vec<f32>,
    pub time1: Linear,
    pub time2: Linear,
    /// Emotion weights → style latent.
    pub style: Linear,
    /// Flattened seed motion (feature-major, `d·seed_frames + f`) → seed latent.
    pub seed: Linear,
    /// Motion features → latent.
    pub input: Linear,
    /// `[cond ‖ x ‖ audio]` → latent.
    pub fuse: Linear,
    /// Rotary inverse frequencies, one per pair of a local head.
    pub inv_freq: Vec<f32>,
    pub layers: Vec<EncoderLayer>,
    /// Latent → motion features.
    pub output: Linear,
}

impl Weights {
    /// Checks `map` (canonical names) against `config` and takes its tensors.
    pub fn from_tensors(map: TensorMap, config: ModelConfig, context: &str) -> Result<Self> {
        keys::check(&map, &config).map_err(|details| Error::Keys {
            context: context.to_string(),
            variant: config.variant.to_string(),
            details,
        })?;
        let mut t = Taker(map);
        let audio = t.linear("speech_linear_encoder.audio_feature_map");
        let text = config.variant.has_text().then(|| t.linear("text_linear_encoder.text_feature_map"));
        let time1 = t.linear("embed_timestep.time_embed.0");
        let time2 = t.linear("embed_timestep.time_embed.2");
        let style = t.linear("style_linear_encoder");
        let seed = t.linear("seed_gesture_linear");
        let input = t.linear("input_process.poseEmbedding");
        let fuse = t.linear("input_process2");
        let output = t.linear("output_process.poseFinal");
        let layers = (0..config.network.layers)
            .map(|i| {
                let p = format!("seqTransEncoder.layers.{i}");
                EncoderLayer {
                    in_proj: Linear::from_torch(
                        t.tensor(&format!("{p}.self_attn.in_proj_weight")),
                        t.tensor(&format!("{p}.self_attn.in_proj_bias")),
                    ),
                    out_proj: t.linear(&format!("{p}.self_attn.out_proj")),
                    linear1: t.linear(&format!("{p}.linear1")),
                    linear2: t.linear(&format!("{p}.linear2")),
                    norm1: t.norm(&format!("{p}.norm1")),
                    norm2: t.norm(&format!("{p}.norm2")),
                }
            })
            .collect();
        let timestep_table = t.tensor("embed_timestep.sequence_pos_encoder.pe").data;
        let inv_freq = t.tensor("rel_pos.inv_freq").data;
        Ok(Self {
            config,
            audio,
            text,
            timestep_table,
            time1,
            time2,
            style,
            seed,
            input,
            fuse,
            inv_freq,
            layers,
            output,
        })
    }

    /// Packs every Linear for inference ([`Linear::pack`]).
    pub fn pack(&mut self) {
        let layers = self
            .layers
            .iter_mut()
            .flat_map(|l| [&mut l.in_proj, &mut l.out_proj, &mut l.linear1, &mut l.linear2]);
        let top = [
            &mut self.audio,
            &mut self.time1,
            &mut self.time2,
            &mut self.style,
            &mut self.seed,
            &mut self.input,
            &mut self.fuse,
            &mut self.output,
        ];
        top.into_iter().chain(self.text.as_mut()).chain(layers).for_each(Linear::pack);
    }

    /// Multiply-adds of one forward pass at batch 1 over `frames` frames, ×2 = FLOPs.
    pub fn flops(&self, frames: usize) -> f64 {
        let tokens = frames + 1;
        let lin = |l: &Linear, rows: usize| 2.0 * (rows * l.d_in * l.d_out) as f64;
        let d = self.config.network.latent;
        let attention =
            if self.config.variant.attends_over_time() { 4.0 * (tokens * tokens * d) as f64 } else { 0.0 };
        let per_layer = |l: &EncoderLayer| {
            let in_proj = if self.config.variant.attends_over_time() {
                lin(&l.in_proj, tokens)
            } else {
                lin(&l.in_proj, tokens) / 3.0
            };
            in_proj + lin(&l.out_proj, tokens) + lin(&l.linear1, tokens) + lin(&l.linear2, tokens) + attention
        };
        let local = 4.0 * (frames * 2 * self.config.network.local_window * d) as f64;
        lin(&self.input, frames)
            + lin(&self.audio, frames)
            + self.text.as_ref().map_or(0.0, |t| lin(t, frames))
            + lin(&self.fuse, frames)
            + lin(&self.output, frames)
            + lin(&self.seed, 1)
            + local
            + self.layers.iter().map(per_layer).sum::<f64>()
    }
}
