//! `config.toml` of a checkpoint folder: the variant and every dimension of the network.
//!
//! Every field has a default, the published DiffuseStyleGesture / OHGesture value, so an empty file (or a
//! bare `.pt`) describes the released models.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use crate::{Error, Result};

/// Which network the weights are for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// DiffuseStyleGesture: audio only, the transformer attends over the 89 time tokens.
    Dsg,
    /// OHGesture with text added to audio, attention over time (the default for new models).
    #[default]
    Ohgesture,
    /// The published OHGesture checkpoint: its transformer sees one token at a time (PEERS.md §G.1).
    OhgestureCompat,
}

impl Variant {
    pub const ALL: [Variant; 3] = [Variant::Dsg, Variant::Ohgesture, Variant::OhgestureCompat];

    pub fn name(self) -> &'static str {
        match self {
            Variant::Dsg => "dsg",
            Variant::Ohgesture => "ohgesture",
            Variant::OhgestureCompat => "ohgesture-compat",
        }
    }

    /// Whether the network has the 300→64 text projection added to the audio projection.
    pub fn has_text(self) -> bool {
        !matches!(self, Variant::Dsg)
    }

    /// Whether the transformer attends over time (otherwise each token attends only to itself).
    pub fn attends_over_time(self) -> bool {
        !matches!(self, Variant::OhgestureCompat)
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Variant::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("unknown variant '{s}' (expected dsg, ohgesture or ohgesture-compat)"))
    }
}

/// Network dimensions. Frame counts are at `ModelConfig::fps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Network {
    /// Motion features per frame (the 1141-d ZeroEGGS vector).
    pub features: usize,
    /// Width d of the token vectors.
    pub latent: usize,
    /// Transformer encoder layers.
    pub layers: usize,
    /// Transformer attention heads (head width latent / heads).
    pub heads: usize,
    /// Transformer feed-forward width.
    pub ff: usize,
    /// Seed (overlap) frames given as the motion condition.
    pub seed_frames: usize,
    /// Frames per window (seed frames included); must be a multiple of `local_window`.
    pub frames: usize,
    /// Window of the causal local attention, in frames.
    pub local_window: usize,
    /// Heads of the rotary rotation and the local attention (head width latent / local_heads, even).
    pub local_heads: usize,
    /// Width of the emotion embedding; the seed embedding gets latent − style_latent.
    pub style_latent: usize,
    /// Width of the audio (and text) projection.
    pub audio_latent: usize,
    /// Rows of the sinusoidal timestep table (the largest timestep + 1).
    pub timestep_table: usize,
    /// LayerNorm epsilon.
    pub layer_norm_eps: f32,
}

impl Default for Network {
    fn default() -> Self {
        Self {
            features: 1141,
            latent: 256,
            layers: 8,
            heads: 4,
            ff: 1024,
            seed_frames: 8,
            frames: 88,
            local_window: 11,
            local_heads: 8,
            style_latent: 64,
            audio_latent: 64,
            timestep_table: 5000,
            layer_norm_eps: 1e-5,
        }
    }
}

/// The audio features the network was trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Audio {
    pub encoder: String,
    /// Feature width per frame.
    pub dim: usize,
}

impl Default for Audio {
    fn default() -> Self {
        Self { encoder: "wavlm-large".into(), dim: 1024 }
    }
}

/// The word vectors of text-conditioned variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Text {
    /// Word-vector width per frame.
    pub dim: usize,
}

impl Default for Text {
    fn default() -> Self {
        Self { dim: 300 }
    }
}

/// Everything `config.toml` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    pub variant: Variant,
    /// Motion frame rate, frames per second.
    pub fps: f64,
    /// Steps T of the cosine noise schedule the network was trained on: its timesteps are 0..T, and
    /// samplers respace this schedule (the peers: 1000; `network.timestep_table` only bounds it).
    pub diffusion_steps: usize,
    /// Emotion names in the order of the style one-hot.
    pub emotions: Vec<String>,
    pub network: Network,
    pub audio: Audio,
    pub text: Text,
    /// Probability that training masks a window's speech (audio features and word vectors zeroed), so
    /// that the network also learns to gesture without it. Where it is above 0, generation may ask for
    /// speech guidance (`generate::Options::speech_guidance`), whose extra pass hears no speech.
    /// 0 (and absent from `config.toml`): the peers' network, which never masks the speech.
    #[serde(skip_serializing_if = "is_zero")]
    pub speech_mask_prob: f64,
}

fn is_zero(p: &f64) -> bool {
    *p == 0.0
}

/// The emotions in the published one-hot order (PEERS.md §G.15), defined in [`takes::Emotion`].
pub const EMOTIONS: [&str; 6] = takes::NAMES;

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            variant: Variant::default(),
            fps: 20.0,
            diffusion_steps: 1000,
            emotions: EMOTIONS.iter().map(|s| s.to_string()).collect(),
            network: Network::default(),
            audio: Audio::default(),
            text: Text::default(),
            speech_mask_prob: 0.0,
        }
    }
}

impl ModelConfig {
    /// The published configuration for `variant`.
    pub fn published(variant: Variant) -> Self {
        Self { variant, ..Self::default() }
    }

    pub fn read(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        let config: Self = toml::from_str(&text)
            .map_err(|e| Error::Config { path: path.to_path_buf(), message: e.to_string() })?;
        config.validate().map_err(|message| Error::Config { path: path.to_path_buf(), message })?;
        Ok(config)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    /// Number of emotions (the style one-hot width).
    pub fn styles(&self) -> usize {
        self.emotions.len()
    }

    /// Checks the relations between dimensions that the network relies on.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let n = &self.network;
        let checks = [
            (
                n.latent.is_multiple_of(n.heads),
                format!("latent {} is not divisible by heads {}", n.latent, n.heads),
            ),
            (
                n.latent.is_multiple_of(n.local_heads) && (n.latent / n.local_heads).is_multiple_of(2),
                format!(
                    "latent {} must split into local_heads {} heads of even width",
                    n.latent, n.local_heads
                ),
            ),
            (
                n.local_window > 0 && n.frames.is_multiple_of(n.local_window),
                format!("frames {} is not a multiple of local_window {}", n.frames, n.local_window),
            ),
            (
                n.style_latent < n.latent,
                format!("style_latent {} must be below latent {}", n.style_latent, n.latent),
            ),
            (n.seed_frames <= n.frames, format!("seed_frames {} exceeds frames {}", n.seed_frames, n.frames)),
            (!self.emotions.is_empty(), "emotions is empty".to_string()),
            (self.fps > 0.0, format!("fps {} must be positive", self.fps)),
            (
                (1..=n.timestep_table).contains(&self.diffusion_steps),
                format!(
                    "diffusion_steps {} must be in 1..={} (network.timestep_table)",
                    self.diffusion_steps, n.timestep_table
                ),
            ),
            (
                (0.0..=1.0).contains(&self.speech_mask_prob),
                format!("speech_mask_prob {} must be in [0, 1]", self.speech_mask_prob),
            ),
        ];
        match checks.into_iter().find(|(ok, _)| !ok) {
            Some((_, message)) => Err(message),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_published_model_and_round_trips() {
        let parsed: ModelConfig = toml::from_str("").unwrap();
        assert_eq!(parsed, ModelConfig::default());
        assert_eq!(parsed.network.features, 1141);
        assert_eq!(parsed.emotions[4], "Angry");
        assert_eq!(parsed.diffusion_steps, 1000, "the peers' schedule, not the timestep table's 5000 rows");
        let c = ModelConfig::published(Variant::OhgestureCompat);
        let back: ModelConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
        assert!(c.to_toml().contains("variant = \"ohgesture-compat\""));
        assert!(!c.to_toml().contains("speech_mask_prob"), "the peers' files stay as they were");
        let masked = ModelConfig { speech_mask_prob: 0.2, ..c };
        assert_eq!(toml::from_str::<ModelConfig>(&masked.to_toml()).unwrap(), masked);
    }

    #[test]
    fn bad_configs_are_rejected_with_the_reason() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("config.toml");
        std::fs::write(&path, "[network]\nframes = 90\n").unwrap();
        let err = ModelConfig::read(&path).unwrap_err().to_string();
        assert!(err.contains("config.toml") && err.contains("frames 90"), "{err}");
        std::fs::write(&path, "varient = \"dsg\"\n").unwrap();
        let err = ModelConfig::read(&path).unwrap_err().to_string();
        assert!(err.contains("varient"), "{err}");
        std::fs::write(&path, "diffusion_steps = 6000\n").unwrap();
        let err = ModelConfig::read(&path).unwrap_err().to_string();
        assert!(err.contains("diffusion_steps 6000 must be in 1..=5000"), "{err}");
        std::fs::write(&path, "speech_mask_prob = 1.5\n").unwrap();
        let err = ModelConfig::read(&path).unwrap_err().to_string();
        assert!(err.contains("speech_mask_prob 1.5 must be in [0, 1]"), "{err}");
        assert!("dsg2".parse::<Variant>().unwrap_err().contains("dsg2"));
        assert_eq!("ohgesture-compat".parse::<Variant>().unwrap(), Variant::OhgestureCompat);
    }
}
