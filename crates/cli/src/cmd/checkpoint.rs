//! The flags that load a generator, shared by `generate` and `serve`.

use clap::Args;
use generate::Generator;
use model::Variant;
use std::path::PathBuf;

#[derive(Args)]
pub struct CheckpointArgs {
    /// Checkpoint folder, or a bare DiffuseStyleGesture/OHGesture .pt or .safetensors (then give --stats).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Network variant, overriding what the checkpoint implies.
    #[arg(long)]
    variant: Option<Variant>,
    /// Gesture statistics (stats.safetensors, a *mean*.npz beside its *std*.npz, or a folder); default:
    /// the checkpoint folder's.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// WavLM weights (.safetensors, .pt, or a Hugging Face folder), for checkpoints that listen through
    /// WavLM (their config.toml names the audio encoder; the acoustic encoder needs nothing).
    #[arg(long)]
    wavlm: Option<PathBuf>,
    /// Where the network runs: cpu (the hand-written network), or a burn device in a build with
    /// `--features burn` (flex) or `--features wgpu` (wgpu, wgpu:N).
    #[arg(long, default_value = "cpu")]
    device: model::DeviceSpec,
}

impl CheckpointArgs {
    /// The generator; when it will encode speech, with the WavLM weights its checkpoint listens
    /// through, if it does (missing `--wavlm` is an error before any work).
    pub fn load(&self, encodes_speech: bool) -> anyhow::Result<Generator> {
        let generator =
            Generator::load_on(&self.checkpoint, self.variant, self.stats.as_deref(), self.device)?;
        if !encodes_speech || !generator.needs_wavlm() {
            return Ok(generator);
        }
        let Some(weights) = &self.wavlm else {
            anyhow::bail!(
                "the checkpoint listens through {}: give its weights with --wavlm",
                generator.config().audio.encoder
            )
        };
        Ok(generator.with_wavlm(super::audio::load_wavlm(weights, None)?))
    }
}
