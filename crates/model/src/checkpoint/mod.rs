//! Checkpoints: a bare PyTorch `.pt` or safetensors state dict (DSG or OHGesture names), or our checkpoint
//! folder (`model.safetensors`, `config.toml`, `stats.safetensors`; DESIGN.md §4).

pub mod keys;
pub mod pickle;
mod pt;
mod st;

pub use pt::{read_pt, read_pt_file, PtFile};
pub use st::{read_safetensors, write_safetensors};

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::{Denoiser, Error, ModelConfig, Result, TensorMap, Variant, Weights};
use keys::Naming;

/// File names inside a checkpoint folder.
pub const MODEL_FILE: &str = "model.safetensors";
pub const CONFIG_FILE: &str = "config.toml";
pub const STATS_FILE: &str = "stats.safetensors";

/// A loaded state dict in canonical (OHGesture) names with the configuration it is for.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub config: ModelConfig,
    pub tensors: TensorMap,
    /// Where it was read from.
    pub source: PathBuf,
    /// The folder's `stats.safetensors`, where there is one.
    pub stats: Option<PathBuf>,
}

impl Checkpoint {
    /// Reads a `.pt`, a `.safetensors` or a checkpoint folder. The variant is, in this order: `variant`,
    /// the folder's `config.toml`, what the key names imply (DSG names → `dsg`, OHGesture names →
    /// `ohgesture-compat`, the published checkpoint's behaviour). The tensors are checked against it.
    pub fn load(path: &Path, variant: Option<Variant>) -> Result<Self> {
        let (raw, folder_config, stats) = if path.is_dir() {
            let config_path = path.join(CONFIG_FILE);
            let config = config_path.is_file().then(|| ModelConfig::read(&config_path)).transpose()?;
            let stats = Some(path.join(STATS_FILE)).filter(|p| p.is_file());
            (read_safetensors(&path.join(MODEL_FILE))?, config, stats)
        } else if is_zip(path)? {
            (read_pt(path)?, None, None)
        } else {
            (read_safetensors(path)?, None, None)
        };
        let naming = Naming::detect(raw.keys().map(String::as_str))
            .map_err(|message| Error::Format { path: path.to_path_buf(), message })?;
        let chosen = variant
            .or(folder_config.as_ref().map(|c| c.variant))
            .or(naming.map(Naming::default_variant))
            .unwrap_or_default();
        let config = ModelConfig { variant: chosen, ..folder_config.unwrap_or_default() };
        let tensors = keys::to_canonical(raw, naming.unwrap_or(Naming::Ohg));
        keys::check(&tensors, &config).map_err(|details| Error::Keys {
            context: path.display().to_string(),
            variant: config.variant.to_string(),
            details,
        })?;
        Ok(Self { config, tensors, source: path.to_path_buf(), stats })
    }

    /// The network of this checkpoint.
    pub fn denoiser(self) -> Result<Denoiser> {
        Ok(Denoiser::new(self.weights()?))
    }

    /// The parameters of this checkpoint, checked against its configuration.
    pub fn weights(self) -> Result<Weights> {
        let context = self.source.display().to_string();
        Weights::from_tensors(self.tensors, self.config, &context)
    }

    /// The network of this checkpoint on `device` ([`crate::open_predictor`]).
    pub fn predictor(self, device: crate::DeviceSpec) -> Result<Box<dyn crate::Predictor>> {
        crate::open_predictor(self.weights()?, device)
    }

    /// Writes a checkpoint folder: `model.safetensors` in the peer names of the variant (DSG names for
    /// `dsg`, OHGesture names otherwise) and PyTorch layout, and `config.toml`. The normalisation
    /// statistics (`STATS_FILE`) are the caller's to write (crate `motion`).
    pub fn save_folder(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.to_path_buf(), source })?;
        let named = keys::from_canonical(self.tensors.clone(), Naming::of(self.config.variant));
        let metadata = HashMap::from([
            ("format".to_string(), "pt".to_string()),
            ("ohgesture.variant".to_string(), self.config.variant.to_string()),
        ]);
        write_safetensors(&dir.join(MODEL_FILE), &named, metadata)?;
        fileio::write_atomic(&dir.join(CONFIG_FILE), self.config.to_toml().as_bytes())?;
        Ok(())
    }
}

/// Whether `path` starts like a zip archive (the `.pt` format); safetensors starts with a header length.
fn is_zip(path: &Path) -> Result<bool> {
    use std::io::Read;
    let mut magic = [0u8; 4];
    let mut f = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let n = f.read(&mut magic).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    Ok(n == 4 && &magic == b"PK\x03\x04")
}
