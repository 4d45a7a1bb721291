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
