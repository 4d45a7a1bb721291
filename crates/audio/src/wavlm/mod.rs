//! WavLM (WavLM-Large by default) in plain Rust f32, inference only.
//!
//! * [`WavLmConfig`]: the structure, from a Hugging Face `config.json` (defaults: WavLM-Large).
//! * [`WavLm::load`]: weights from `.safetensors` (Hugging Face or unilm tensor names).
//! * [`WavLm::forward`]: one waveform → conv features, hidden states, last hidden state.
//! * [`encode`]: the peers' windowing for whole files at the motion rate (20 fps) or natively (50 Hz).
//!
//! Matrix products run on the denoiser's kernels (the `kernels` crate: AVX-512 or AVX2 tiles from
//! weights packed at load, the `gemm` crate elsewhere): the network is a fixed chain of large products
//! whose layouts we choose, so the convolutions become products over zero-copy strided views (im2col
//! for free), with no framework overhead.

mod attention;
mod config;
mod conv;
pub mod encode;
mod keys;
mod model;

pub use crate::tensors::{RandomTensors, Tensor, TensorMap, TensorSource};
pub use config::WavLmConfig;
pub use keys::canonical_name;
pub use model::{WavLm, WavLmOutput};

/// WavLM checkpoints' names: Hugging Face's, or unilm's turned into them.
pub const NAMING: crate::tensors::Naming =
    crate::tensors::Naming { network: "WavLM", canonical: canonical_name };

use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Where the weights and the configuration of a WavLM are.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightFiles {
    pub weights: PathBuf,
    /// `None`: WavLM-Large's structure.
    pub config: Option<PathBuf>,
}

impl WeightFiles {
    /// `path` is a weights file or a Hugging Face folder (`model.safetensors`, else `pytorch_model.bin`,
    /// beside `config.json`). A `config.json` beside a weights file is used too; `config` overrides both.
    pub fn locate(path: &Path, config: Option<&Path>) -> Result<Self> {
        let (folder, weights) = if path.is_dir() {
            let found =
                ["model.safetensors", "pytorch_model.bin"].iter().map(|n| path.join(n)).find(|p| p.exists());
            let weights = found.ok_or_else(|| Error::Weights {
                path: path.to_owned(),
                what: "no model.safetensors or pytorch_model.bin in this folder".into(),
            })?;
            (path.to_owned(), weights)
        } else {
            (path.parent().unwrap_or(Path::new(".")).to_owned(), path.to_owned())
        };
        let beside = folder.join("config.json");
        let config = config.map(Path::to_owned).or_else(|| beside.exists().then_some(beside));
        Ok(Self { weights, config })
    }

    /// Whether the weights are a PyTorch pickle (`.pt`, `.bin`, `.pth`, `.ckpt`), which this crate does
    /// not read: the caller reads them (crate `model`'s reader) and calls [`WavLm::from_tensors`].
    pub fn is_pickle(&self) -> bool {
        let ext = self.weights.extension().and_then(|e| e.to_str()).unwrap_or("");
        matches!(ext, "pt" | "bin" | "pth" | "ckpt")
    }

    /// The configuration file's settings, or WavLM-Large's.
    pub fn load_config(&self) -> Result<WavLmConfig> {
        match &self.config {
            Some(c) => WavLmConfig::from_json_file(c),
            None => Ok(WavLmConfig::large()),
        }
    }
}

impl WavLm {
    /// Loads a WavLM from a safetensors file or Hugging Face folder ([`WeightFiles::locate`]).
    pub fn load(path: &Path, config: Option<&Path>) -> Result<Self> {
        let files = WeightFiles::locate(path, config)?;
        if files.is_pickle() {
            return Err(Error::Weights {
                path: files.weights,
                what: "PyTorch pickle weights: read them with the ohgesture CLI (or convert to safetensors)"
                    .into(),
            });
        }
        let config = files.load_config()?;
        let mut tensors = TensorMap::from_safetensors(&files.weights, NAMING)?;
        tracing::info!(
            "WavLM: {} layers, hidden {}, from {}",
            config.num_hidden_layers,
            config.hidden_size,
            files.weights.display()
        );
        Self::from_tensors(config, &mut tensors)
    }
}
