//! The WavLM network (HF `WavLMModel` with `do_stable_layer_norm=True`, i.e. WavLM-Large), inference only.

use super::attention::{position_buckets, Attention};
use super::config::WavLmConfig;
use super::conv::{permute_conv_weight, ConvLayer, PosConv};
use crate::layers::{gelu, LayerNorm, Linear, Mat, Weight};
use crate::tensors::{RandomTensors, TensorSource};
use crate::{Error, Result};

/// One pre-LN transformer layer.
#[derive(Debug, Clone)]
struct EncoderLayer {
    norm: LayerNorm,
    attention: Attention,
    final_norm: LayerNorm,
    fc1: Linear,
    fc2: Linear,
}

/// A loaded WavLM.
#[derive(Debug, Clone)]
pub struct WavLm {
    config: WavLmConfig,
    conv: Vec<ConvLayer>,
    projection_norm: LayerNorm,
    projection: Linear,
    pos_conv: PosConv,
    /// Layer 0's relative position embedding, (num_buckets × heads).
    rel_embed: Mat,
    layers: Vec<EncoderLayer>,
    final_norm: LayerNorm,
}

/// What one forward pass returns. Shapes are (frames × channels), frames = `config.n_frames(samples)`.
#[derive(Debug, Clone)]
pub struct WavLmOutput {
    /// The conv features after `feature_projection.layer_norm` (T × conv_dim[-1]).
    pub extract_features: Mat,
    /// HF `hidden_states`: the input of every layer (after the positional conv) and the last layer's
    /// output, all *without* the final layer norm (num_layers + 1 entries). Empty unless requested.
    pub hidden_states: Vec<Mat>,
    /// The last layer after the encoder's final layer norm (HF `last_hidden_state`, unilm
    /// `extract_features(wav)[0]`, what the peers use).
    pub last_hidden_state: Mat,
}

impl WavLm {
    /// Builds the network from named tensors (HF or unilm names), checking every shape. Tensors the
    /// network does not use (e.g. `masked_spec_embed`) are ignored and logged.
    pub fn from_tensors(config: WavLmConfig, tensors: &mut dyn TensorSource) -> Result<Self> {
        config.validate().map_err(|what| Error::Weights { path: tensors.path().to_owned(), what })?;
        let c = &config;
        let eps = c.layer_norm_eps;
        let mut conv = Vec::new();
        let mut in_ch = 1;
        for (i, ((&out, &k), &s)) in c.conv_dim.iter().zip(&c.conv_kernel).zip(&c.conv_stride).enumerate() {
            let p = format!("feature_extractor.conv_layers.{i}");
            let w = tensors.take(&format!("{p}.conv.weight"), &[out, in_ch, k])?;
            let bias =
                if c.conv_bias { Some(tensors.take(&format!("{p}.conv.bias"), &[out])?) } else { None };
            // The conv layers' LayerNorms use PyTorch's default eps (1e-5), not layer_norm_eps.
            let norm = layer_norm(tensors, &format!("{p}.layer_norm"), out, 1e-5)?;
            conv.push(ConvLayer {
                weight: Weight::new(permute_conv_weight(&w, out, in_ch, k)),
                bias,
                kernel: k,
                stride: s,
                in_channels: in_ch,
                norm,
            });
            in_ch = out;
        }
        let h = c.hidden_size;
        let projection_norm = layer_norm(tensors, "feature_projection.layer_norm", in_ch, eps)?;
        let projection = linear(tensors, "feature_projection.projection", h, in_ch)?;
        let (k, groups) = (c.num_conv_pos_embeddings, c.num_conv_pos_embedding_groups);
        let pc = "encoder.pos_conv_embed.conv";
        let g = tensors.take(&format!("{pc}.weight_g"), &[1, 1, k])?;
        let v = tensors.take(&format!("{pc}.weight_v"), &[h, h / groups, k])?;
        let pos_bias = tensors.take(&format!("{pc}.bias"), &[h])?;
        let pos_conv = PosConv::from_weight_norm(&g, &v, pos_bias, h, groups, k);
        let heads = c.num_attention_heads;
        let rel =
            tensors.take("encoder.layers.0.attention.rel_attn_embed.weight", &[c.num_buckets, heads])?;
        let rel_embed = Mat { rows: c.num_buckets, cols: heads, data: rel };
        let layers =
            (0..c.num_hidden_layers).map(|i| encoder_layer(tensors, c, i)).collect::<Result<Vec<_>>>()?;
        let final_norm = layer_norm(tensors, "encoder.layer_norm", h, eps)?;
        let leftover = tensors.leftover();
        if !leftover.is_empty() {
            tracing::debug!("{}: unused tensors {:?}", tensors.path().display(), leftover);
        }
        Ok(Self { config, conv, projection_norm, projection, pos_conv, rel_embed, layers, final_norm })
    }

    /// A network of this structure with deterministic random parameters ([`RandomTensors`]): for
    /// benchmarks of the real shape without the real weights.
    pub fn random(config: WavLmConfig, seed: u64) -> Result<Self> {
        Self::from_tensors(config, &mut RandomTensors::new(seed))
    }

    pub fn config(&self) -> &WavLmConfig {
        &self.config
    }

    /// Runs the network on a waveform (16 kHz mono, *not* normalised, as the peers feed it).
    /// With `keep_hidden`, [`WavLmOutput::hidden_states`] is filled. Errors when the waveform is shorter
    /// than one frame's receptive field.
    pub fn forward(&self, samples: &[f32], keep_hidden: bool) -> Result<WavLmOutput> {
        let needed = self.config.receptive_field();
        if samples.len() < needed {
            return Err(Error::Input {
                what: format!("WavLM needs at least {needed} samples, got {}", samples.len()),
            });
        }
        let mut x = Mat { rows: samples.len(), cols: 1, data: samples.to_vec() };
        for layer in &self.conv {
            x = layer.forward(&x);
        }
        self.projection_norm.forward_inplace(&mut x);
        let extract_features = x;
        let mut hidden = self.projection.forward(&extract_features);
        let pos = self.pos_conv.forward(&hidden);
        for (a, b) in hidden.data.iter_mut().zip(&pos.data) {
            *a += b;
        }
        let t = hidden.rows;
        let buckets = position_buckets(t, self.config.num_buckets, self.config.max_bucket_distance);
        let mut hidden_states = Vec::new();
        for layer in &self.layers {
            if keep_hidden {
                hidden_states.push(hidden.clone());
            }
            hidden = self.layer_forward(layer, hidden, &buckets);
        }
        if keep_hidden {
            hidden_states.push(hidden.clone());
        }
        self.final_norm.forward_inplace(&mut hidden);
        Ok(WavLmOutput { extract_features, hidden_states, last_hidden_state: hidden })
    }

    fn layer_forward(&self, layer: &EncoderLayer, mut x: Mat, buckets: &[u32]) -> Mat {
        let attn = layer.attention.forward(&layer.norm.forward(&x), buckets, &self.rel_embed);
        add_inplace(&mut x, &attn);
        let mut ff = layer.fc1.forward(&layer.final_norm.forward(&x));
        gelu(&mut ff.data);
        add_inplace(&mut x, &layer.fc2.forward(&ff));
        x
    }

    /// Multiply-adds ×2 of one forward pass over `n_samples` samples (for GFLOP/s figures).
    pub fn flops(&self, n_samples: usize) -> f64 {
        let c = &self.config;
        let mut len = n_samples;
        let mut flops = 0.0;
        let mut in_ch = 1;
        for ((&out, &k), &s) in c.conv_dim.iter().zip(&c.conv_kernel).zip(&c.conv_stride) {
            len = if len < k { 0 } else { (len - k) / s + 1 };
            flops += 2.0 * (len * out * k * in_ch) as f64;
            in_ch = out;
        }
        let (t, h, f) = (len as f64, c.hidden_size as f64, c.intermediate_size as f64);
        flops += 2.0 * t * in_ch as f64 * h; // projection
        flops +=
            2.0 * t * h * (h / c.num_conv_pos_embedding_groups as f64) * c.num_conv_pos_embeddings as f64;
        let per_layer = 2.0 * t * (4.0 * h * h + 2.0 * h * f) + 2.0 * 2.0 * t * t * h;
        flops + per_layer * c.num_hidden_layers as f64
    }
}

fn add_inplace(x: &mut Mat, y: &Mat) {
    for (a, b) in x.data.iter_mut().zip(&y.data) {
        *a += b;
    }
}

fn layer_norm(t: &mut dyn TensorSource, prefix: &str, n: usize, eps: f64) -> Result<LayerNorm> {
    Ok(LayerNorm {
        weight: t.take(&format!("{prefix}.weight"), &[n])?,
        bias: t.take(&format!("{prefix}.bias"), &[n])?,
        eps,
    })
}

fn linear(t: &mut dyn TensorSource, prefix: &str, out: usize, inp: usize) -> Result<Linear> {
    let weight = Mat { rows: out, cols: inp, data: t.take(&format!("{prefix}.weight"), &[out, inp])? };
    let bias = t.take_optional(&format!("{prefix}.bias"), &[out])?;
    Ok(Linear::new(weight, bias))
}

fn encoder_layer(t: &mut dyn TensorSource, c: &WavLmConfig, i: usize) -> Result<EncoderLayer> {
    let p = format!("encoder.layers.{i}");
    let (h, heads, eps) = (c.hidden_size, c.num_attention_heads, c.layer_norm_eps);
    let q = linear(t, &format!("{p}.attention.q_proj"), h, h)?;
    let k = linear(t, &format!("{p}.attention.k_proj"), h, h)?;
    let v = linear(t, &format!("{p}.attention.v_proj"), h, h)?;
    let mut qkv_w = q.weight.mat.data;
    qkv_w.extend_from_slice(&k.weight.mat.data);
    qkv_w.extend_from_slice(&v.weight.mat.data);
    let zeros = || vec![0.0; h];
    let mut qkv_b = q.bias.unwrap_or_else(zeros);
    qkv_b.extend(k.bias.unwrap_or_else(zeros));
    qkv_b.extend(v.bias.unwrap_or_else(zeros));
    let attention = Attention {
        qkv: Linear::new(Mat { rows: 3 * h, cols: h, data: qkv_w }, Some(qkv_b)),
        out_proj: linear(t, &format!("{p}.attention.out_proj"), h, h)?,
        gate: linear(t, &format!("{p}.attention.gru_rel_pos_linear"), 8, c.head_dim())?,
        gate_const: t.take(&format!("{p}.attention.gru_rel_pos_const"), &[1, heads, 1, 1])?,
        heads,
    };
    Ok(EncoderLayer {
        norm: layer_norm(t, &format!("{p}.layer_norm"), h, eps)?,
        attention,
        final_norm: layer_norm(t, &format!("{p}.final_layer_norm"), h, eps)?,
        fc1: linear(t, &format!("{p}.feed_forward.intermediate_dense"), c.intermediate_size, h)?,
        fc2: linear(t, &format!("{p}.feed_forward.output_dense"), h, c.intermediate_size)?,
    })
}
