//! A Whisper checkpoint folder as Hugging Face publishes it: `config.json` (the structure),
//! `generation_config.json` (suppressed tokens, alignment heads, languages; optional),
//! `tokenizer.json`, and `model.safetensors`.

use crate::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The network's structure (`config.json`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct WhisperConfig {
    #[serde(default)]
    pub model_type: String,
    pub vocab_size: usize,
    pub num_mel_bins: usize,
    pub d_model: usize,
    pub encoder_layers: usize,
    pub encoder_attention_heads: usize,
    pub decoder_layers: usize,
    pub decoder_attention_heads: usize,
    pub encoder_ffn_dim: usize,
    pub decoder_ffn_dim: usize,
    /// Encoder positions: 1500 (30 s at 50 per second, after the stride-2 convolution).
    pub max_source_positions: usize,
    /// Decoder positions (448).
    pub max_target_positions: usize,
    #[serde(default = "gelu")]
    pub activation_function: String,
}

fn gelu() -> String {
    "gelu".into()
}

/// What decoding needs beyond the network (`generation_config.json`); every field optional.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct GenerationConfig {
    #[serde(default)]
    pub suppress_tokens: Option<Vec<u32>>,
    #[serde(default)]
    pub begin_suppress_tokens: Option<Vec<u32>>,
    /// `[layer, head]` pairs whose cross-attention follows the speech (word timings).
    #[serde(default)]
    pub alignment_heads: Option<Vec<[usize; 2]>>,
    #[serde(default)]
    pub lang_to_id: Option<std::collections::BTreeMap<String, u32>>,
}

/// The files of one checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFiles {
    pub config: PathBuf,
    pub generation: Option<PathBuf>,
    pub tokenizer: PathBuf,
    pub weights: PathBuf,
}

impl ModelFiles {
    /// `path` is a checkpoint folder, or its `model.safetensors` (the other files beside it).
    pub fn locate(path: &Path) -> Result<Self> {
        let (dir, weights) = if path.is_dir() {
            (path.to_owned(), path.join("model.safetensors"))
        } else {
            (path.parent().unwrap_or(Path::new(".")).to_owned(), path.to_owned())
        };
        let need = |file: PathBuf, what: &str| {
            if file.is_file() {
                Ok(file)
            } else {
                Err(Error::model(path, format!("no {what} at {} (a Hugging Face Whisper folder has config.json, tokenizer.json and model.safetensors)", file.display())))
            }
        };
        let generation = dir.join("generation_config.json");
        Ok(Self {
            config: need(dir.join("config.json"), "config.json")?,
            generation: generation.is_file().then_some(generation),
            tokenizer: dir.join("tokenizer.json"),
            weights: need(weights, "weights")?,
        })
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
    serde_json::from_str(&text).map_err(|e| Error::model(path, format!("line {}: {e}", e.line())))
}

impl WhisperConfig {
    /// openai's multilingual sizes by name (`tiny`, `base`, `small`, `medium`, `large`): the structure
    /// only, for benchmarks and estimates.
    pub fn size(name: &str) -> Option<Self> {
        let (d_model, layers, heads) = match name {
            "tiny" => (384, 4, 6),
            "base" => (512, 6, 8),
            "small" => (768, 12, 12),
            "medium" => (1024, 24, 16),
            "large" => (1280, 32, 20),
            _ => return None,
        };
        Some(Self {
            model_type: "whisper".into(),
            vocab_size: 51865,
            num_mel_bins: 80,
            d_model,
            encoder_layers: layers,
            encoder_attention_heads: heads,
            decoder_layers: layers,
            decoder_attention_heads: heads,
            encoder_ffn_dim: 4 * d_model,
            decoder_ffn_dim: 4 * d_model,
            max_source_positions: 1500,
            max_target_positions: 448,
            activation_function: gelu(),
        })
    }

    /// Reads and checks `config.json`: a Whisper, with head counts that divide the width.
    pub fn read(path: &Path) -> Result<Self> {
        let value: serde_json::Value = read_json(path)?;
        let kind = value.get("model_type").and_then(|v| v.as_str()).unwrap_or("");
        if kind != "whisper" {
            return Err(Error::model(path, format!("model_type is \"{kind}\", expected \"whisper\"")));
        }
        let config: Self = serde_json::from_value(value)
            .map_err(|e| Error::model(path, format!("not a Whisper configuration: {e}")))?;
        config.check().map_err(|what| Error::model(path, what))?;
        Ok(config)
    }

    fn check(&self) -> std::result::Result<(), String> {
        let heads = [
            ("encoder_attention_heads", self.encoder_attention_heads),
            ("decoder_attention_heads", self.decoder_attention_heads),
        ];
        for (name, h) in heads {
            if h == 0 || !self.d_model.is_multiple_of(h) {
                return Err(format!("{name} {h} does not divide d_model {}", self.d_model));
            }
        }
        if self.activation_function != "gelu" {
            return Err(format!(
                "activation_function \"{}\": only \"gelu\" is implemented",
                self.activation_function
            ));
        }
        let sizes = [
            ("d_model", self.d_model),
            ("num_mel_bins", self.num_mel_bins),
            ("encoder_ffn_dim", self.encoder_ffn_dim),
            ("decoder_ffn_dim", self.decoder_ffn_dim),
            ("max_source_positions", self.max_source_positions),
            ("vocab_size", self.vocab_size),
        ];
        if let Some((name, _)) = sizes.iter().find(|(_, v)| *v == 0) {
            return Err(format!("{name} is 0: expected a positive size"));
        }
        if self.max_target_positions < 8 {
            return Err(format!(
                "max_target_positions {}: expected at least 8 (the prompt and a few words)",
                self.max_target_positions
            ));
        }
        Ok(())
    }
}

impl GenerationConfig {
    pub fn read(path: &Path) -> Result<Self> {
        read_json(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_must_be_positive_and_heads_divide_the_width() {
        let ok = WhisperConfig::size("tiny").unwrap();
        assert_eq!(ok.check(), Ok(()));
        let zero = WhisperConfig { num_mel_bins: 0, ..ok.clone() };
        assert!(zero.check().unwrap_err().contains("num_mel_bins is 0"));
        let heads = WhisperConfig { decoder_attention_heads: 5, ..ok.clone() };
        assert!(heads.check().unwrap_err().contains("decoder_attention_heads 5"));
        let short = WhisperConfig { max_target_positions: 4, ..ok };
        assert!(short.check().unwrap_err().contains("max_target_positions 4"));
    }
}
