//! WavLM's structure, read from a Hugging Face `config.json` (field names as `transformers.WavLMConfig`).

use crate::{Error, Result};
use serde::Deserialize;
use std::path::Path;

/// The settings that shape the network. Defaults are WavLM-Large (`microsoft/wavlm-large`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct WavLmConfig {
    pub hidden_size: usize,
    pub num_hidden_layers: usize,
    pub num_attention_heads: usize,
    pub intermediate_size: usize,
    pub conv_dim: Vec<usize>,
    pub conv_kernel: Vec<usize>,
    pub conv_stride: Vec<usize>,
    pub conv_bias: bool,
    pub num_conv_pos_embeddings: usize,
    pub num_conv_pos_embedding_groups: usize,
    pub num_buckets: usize,
    pub max_bucket_distance: usize,
    pub layer_norm_eps: f64,
    /// Only `"layer"` (WavLM-Large) is implemented; `"group"` is WavLM-Base.
    pub feat_extract_norm: String,
    /// Only `true` (pre-LN layers, WavLM-Large) is implemented.
    pub do_stable_layer_norm: bool,
    pub hidden_act: String,
    pub feat_extract_activation: String,
}

/// The longest hop and kernel accepted, in samples (WavLM-Large hops 320 and its widest kernel is 10).
const MAX_HOP: usize = 1 << 16;

/// unilm's `conv_feature_layers`, a Python expression such as `[(512,10,5)] + [(512,3,2)] * 4`: a sum of
/// lists of `(dim, kernel, stride)` tuples, each list optionally repeated. Returns the layers in order.
fn conv_layers(expr: &str) -> std::result::Result<Vec<(usize, usize, usize)>, String> {
    let mut layers = Vec::new();
    for term in expr.split('+') {
        let (list, times) = match term.rsplit_once('*') {
            Some((list, n)) => {
                (list, n.trim().parse::<usize>().map_err(|_| format!("'{}' is not a count", n.trim()))?)
            }
            None => (term, 1),
        };
        let inner = list.trim().strip_prefix('[').and_then(|l| l.strip_suffix(']'));
        let inner = inner.ok_or_else(|| format!("'{}' is not a [...] list", list.trim()))?;
        let mut tuples = Vec::new();
        for tuple in inner.split(')').map(str::trim).filter(|t| !t.is_empty()) {
            let body = tuple.trim_start_matches(',').trim().strip_prefix('(');
            let body = body.ok_or_else(|| format!("'{tuple})' is not a (dim, kernel, stride) tuple"))?;
            let n: Vec<usize> = body
                .split(',')
                .map(|x| x.trim().parse())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| format!("'({body})' is not three integers"))?;
            let [dim, kernel, stride] = n[..] else {
                return Err(format!("'({body})' is not three integers"));
            };
            tuples.push((dim, kernel, stride));
        }
        if times > 64 || layers.len() + tuples.len() * times > 64 {
            return Err("more than 64 conv layers".into());
        }
        for _ in 0..times {
            layers.extend_from_slice(&tuples);
        }
    }
    Ok(layers)
}

impl Default for WavLmConfig {
    fn default() -> Self {
        Self::large()
    }
}

impl WavLmConfig {
    /// WavLM-Large: 7 conv layers (512 ch), 1024-d, 24 layers, 16 heads, FFN 4096.
    pub fn large() -> Self {
        Self {
            hidden_size: 1024,
            num_hidden_layers: 24,
            num_attention_heads: 16,
            intermediate_size: 4096,
            conv_dim: vec![512; 7],
            conv_kernel: vec![10, 3, 3, 3, 3, 2, 2],
            conv_stride: vec![5, 2, 2, 2, 2, 2, 2],
            conv_bias: false,
            num_conv_pos_embeddings: 128,
            num_conv_pos_embedding_groups: 16,
            num_buckets: 320,
            max_bucket_distance: 800,
            layer_norm_eps: 1e-5,
            feat_extract_norm: "layer".into(),
            do_stable_layer_norm: true,
            hidden_act: "gelu".into(),
            feat_extract_activation: "gelu".into(),
        }
    }

    /// Reads and checks a `config.json`.
    pub fn from_json_file(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
        let config: Self = serde_json::from_str(&text)
            .map_err(|e| Error::Weights { path: path.to_owned(), what: format!("WavLM config.json: {e}") })?;
        config.validate().map_err(|what| Error::Weights { path: path.to_owned(), what })?;
        Ok(config)
    }

    /// The structure of an original (microsoft/unilm) checkpoint, from the `cfg` dict that
    /// `WavLM-Large.pt` carries beside its weights. Keys it lacks take unilm's `WavLMConfig` defaults
    /// (WavLM-Base's), as unilm's own loader does; the result is checked by [`Self::validate`].
    pub fn from_unilm(cfg: &serde_json::Map<String, serde_json::Value>) -> std::result::Result<Self, String> {
        let int = |key: &str, default: usize| -> std::result::Result<usize, String> {
            cfg.get(key).map_or(Ok(default), |v| {
                v.as_u64()
                    .map(|n| n as usize)
                    .ok_or_else(|| format!("cfg.{key}: expected an integer, found {v}"))
            })
        };
        let flag = |key: &str, default: bool| -> std::result::Result<bool, String> {
            cfg.get(key).map_or(Ok(default), |v| {
                v.as_bool().ok_or_else(|| format!("cfg.{key}: expected a bool, found {v}"))
            })
        };
        let text = |key: &str, default: &str| -> std::result::Result<String, String> {
            cfg.get(key).map_or(Ok(default.to_string()), |v| {
                v.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| format!("cfg.{key}: expected a string, found {v}"))
            })
        };
        let layers =
            conv_layers(&text("conv_feature_layers", "[(512,10,5)] + [(512,3,2)] * 4 + [(512,2,2)] * 2")?)
                .map_err(|e| format!("cfg.conv_feature_layers: {e}"))?;
        let config = Self {
            hidden_size: int("encoder_embed_dim", 768)?,
            num_hidden_layers: int("encoder_layers", 12)?,
            num_attention_heads: int("encoder_attention_heads", 12)?,
            intermediate_size: int("encoder_ffn_embed_dim", 3072)?,
            conv_dim: layers.iter().map(|l| l.0).collect(),
            conv_kernel: layers.iter().map(|l| l.1).collect(),
            conv_stride: layers.iter().map(|l| l.2).collect(),
            conv_bias: flag("conv_bias", false)?,
            num_conv_pos_embeddings: int("conv_pos", 128)?,
            num_conv_pos_embedding_groups: int("conv_pos_groups", 16)?,
            num_buckets: int("num_buckets", 320)?,
            max_bucket_distance: int("max_distance", 1280)?,
            layer_norm_eps: 1e-5,
            feat_extract_norm: match text("extractor_mode", "default")?.as_str() {
                "layer_norm" => "layer".into(),
                _ => "group".into(),
            },
            do_stable_layer_norm: flag("layer_norm_first", false)?,
            hidden_act: text("activation_fn", "gelu")?,
            feat_extract_activation: "gelu".into(),
        };
        if !flag("relative_position_embedding", false)? || !flag("gru_rel_pos", false)? {
            return Err(
                "cfg: only relative_position_embedding and gru_rel_pos (WavLM-Large) are implemented".into(),
            );
        }
        config.validate()?;
        Ok(config)
    }

    /// Checks that this is a structure the implementation supports.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let n = self.conv_dim.len();
        if n == 0 || self.conv_kernel.len() != n || self.conv_stride.len() != n {
            return Err(format!(
                "conv_dim, conv_kernel and conv_stride need the same non-zero length (got {}, {}, {})",
                n,
                self.conv_kernel.len(),
                self.conv_stride.len()
            ));
        }
        if self.conv_kernel.contains(&0) || self.conv_stride.contains(&0) || self.conv_dim.contains(&0) {
            return Err("conv_dim, conv_kernel and conv_stride must be positive".into());
        }
        let hop =
            self.conv_stride.iter().try_fold(1usize, |h, &s| h.checked_mul(s).filter(|&h| h <= MAX_HOP));
        if hop.is_none() || self.conv_kernel.iter().any(|&k| k > MAX_HOP) {
            return Err(format!(
                "conv kernels and the product of conv strides must be at most {MAX_HOP} samples"
            ));
        }
        if self.feat_extract_norm != "layer" || !self.do_stable_layer_norm {
            return Err(format!(
                "only the WavLM-Large structure is implemented (feat_extract_norm \"layer\", do_stable_layer_norm \
                 true); got \"{}\", {}",
                self.feat_extract_norm, self.do_stable_layer_norm
            ));
        }
        if self.hidden_act != "gelu" || self.feat_extract_activation != "gelu" {
            return Err(format!(
                "only gelu activations are implemented (hidden_act \"{}\", feat_extract_activation \"{}\")",
                self.hidden_act, self.feat_extract_activation
            ));
        }
        let (h, heads, groups) =
            (self.hidden_size, self.num_attention_heads, self.num_conv_pos_embedding_groups);
        if h == 0 || heads == 0 || !h.is_multiple_of(heads) || groups == 0 || !h.is_multiple_of(groups) {
            return Err(format!(
                "hidden_size {h} must be a positive multiple of num_attention_heads {heads} and of \
                 num_conv_pos_embedding_groups {groups}"
            ));
        }
        if self.num_buckets < 4
            || self.max_bucket_distance <= self.num_buckets / 4
            || self.num_conv_pos_embeddings == 0
        {
            return Err(
                "num_buckets ≥ 4, max_bucket_distance > num_buckets/4 and num_conv_pos_embeddings ≥ 1 needed"
                    .into(),
            );
        }
        Ok(())
    }

    pub fn head_dim(&self) -> usize {
        self.hidden_size / self.num_attention_heads
    }

    /// Frames the conv feature extractor makes of `n_samples` samples (0 when too short).
    pub fn n_frames(&self, n_samples: usize) -> usize {
        self.conv_kernel.iter().zip(&self.conv_stride).fold(n_samples, |len, (&k, &s)| {
            if len < k {
                0
            } else {
                (len - k) / s + 1
            }
        })
    }

    /// The samples one output frame advances by (the product of the strides: 320 for WavLM-Large).
    pub fn hop_samples(&self) -> usize {
        self.conv_stride.iter().product()
    }

    /// The receptive field of one frame in samples (400 for WavLM-Large).
    pub fn receptive_field(&self) -> usize {
        let mut field = 1;
        let mut jump = 1;
        for (&k, &s) in self.conv_kernel.iter().zip(&self.conv_stride) {
            field += (k - 1) * jump;
            jump *= s;
        }
        field
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unilm_cfg_gives_the_same_structure_as_hugging_face() {
        let cfg = serde_json::json!({
            "extractor_mode": "layer_norm", "encoder_layers": 24, "encoder_embed_dim": 1024,
            "encoder_ffn_embed_dim": 4096, "encoder_attention_heads": 16, "activation_fn": "gelu",
            "layer_norm_first": true, "conv_feature_layers": "[(512,10,5)] + [(512,3,2)] * 4 + [(512,2,2)] * 2",
            "conv_bias": false, "conv_pos": 128, "conv_pos_groups": 16, "relative_position_embedding": true,
            "num_buckets": 320, "max_distance": 800, "gru_rel_pos": true, "dropout": 0.1,
        });
        assert_eq!(WavLmConfig::from_unilm(cfg.as_object().unwrap()).unwrap(), WavLmConfig::large());
    }

    #[test]
    fn bad_unilm_cfgs_name_the_key() {
        let cases = [
            (serde_json::json!({"encoder_layers": "two"}), "cfg.encoder_layers"),
            (serde_json::json!({"relative_position_embedding": false}), "relative_position_embedding"),
            (
                serde_json::json!({"relative_position_embedding": true, "gru_rel_pos": true,
                    "conv_feature_layers": "[(512,10)]"}),
                "cfg.conv_feature_layers",
            ),
            (
                serde_json::json!({"relative_position_embedding": true, "gru_rel_pos": true,
                    "conv_feature_layers": "[(512,2,2)] * 1000"}),
                "64 conv layers",
            ),
            (
                serde_json::json!({"relative_position_embedding": true, "gru_rel_pos": true,
                    "conv_feature_layers": "[(512,10,4294967296)] * 3"}),
                "at most 65536",
            ),
        ];
        for (cfg, expected) in cases {
            let err = WavLmConfig::from_unilm(cfg.as_object().unwrap()).unwrap_err();
            assert!(err.contains(expected), "{err}");
        }
    }

    #[test]
    fn large_geometry_matches_the_peers() {
        let c = WavLmConfig::large();
        assert!(c.validate().is_ok());
        assert_eq!(c.n_frames(70400), 219);
        assert_eq!(c.n_frames(16000), 49);
        assert_eq!(c.n_frames(399), 0);
        assert_eq!(c.hop_samples(), 320);
        assert_eq!(c.receptive_field(), 400);
    }

    #[test]
    fn unsupported_structures_are_refused() {
        let base = WavLmConfig {
            feat_extract_norm: "group".into(),
            do_stable_layer_norm: false,
            ..WavLmConfig::large()
        };
        assert!(base.validate().unwrap_err().contains("WavLM-Large"));
        let odd = WavLmConfig { num_attention_heads: 7, ..WavLmConfig::large() };
        assert!(odd.validate().is_err());
    }
}
