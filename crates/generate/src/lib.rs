//! Long-form generation (PEERS.md §D.1 with the fixes of DESIGN.md §6): speech features of any length
//! from half a second up become normalised 1141-d motion, one 88-frame window at a time.
//!
//! Window i covers timeline frames `[80·i − 8, 80·i + 80)` at the motion rate (20 fps for the
//! published models): 8 seed frames that overlap the previous window's last 8, then 80 new frames.
//! The first window's seed is given by the caller (the mean pose or a user's BVH); every later seed is
//! the previous window's last 8 frames. Joins get the root shifted onto the previous window and an
//! 8-frame linear cross-fade (the peers blend one frame, G.5). The last window is padded and the output
//! trimmed to the input's length (the peers drop the tail and crash below 4 s, G.7). Text, audio and
//! motion share one window (the peers shift text 8 frames early, G.3).

mod emotion;
#[cfg(test)]
mod fake;
mod feed;
mod guided;
pub mod pipeline;
mod plan;
mod session;
mod stitch;

pub use emotion::{parse_emotion, EmotionError};
pub use feed::{SpeechEncoder, SPEECH_RATE_HZ};
pub use pipeline::{Generated, Generator, OutputOptions, Settings, Speech, Stream};
pub use plan::WindowPlan;
pub use session::Session;

use diffusion::Sampler;
use std::path::PathBuf;
use std::time::Instant;

/// What the model hears and reads, at the motion frame rate, row-major `(frames, dim)`.
#[derive(Debug, Clone, Copy)]
pub struct Conditions<'a> {
    pub frames: usize,
    /// Audio features `(frames, audio_dim)`.
    pub audio: &'a [f32],
    pub audio_dim: usize,
    /// Word vectors `(frames, text_dim)`, silence as zeros; for text-conditioned variants.
    pub text: Option<&'a [f32]>,
}

/// What the unconditional branch of classifier-free guidance sees.
#[derive(Debug, Clone, PartialEq)]
pub enum Unconditional {
    /// c∅: seed and emotion masked, as the paper's guidance.
    Null,
    /// The same seed with another emotion: the paper's emotion interpolation, c∅ = [s, e2, a, v].
    Emotion(Vec<f32>),
}

/// Sampling settings of one generation.
#[derive(Debug, Clone)]
pub struct Options {
    pub sampler: Sampler,
    /// Reverse steps (1000 = the faithful DDPM; fewer respaces the schedule).
    pub steps: usize,
    /// Guidance γ in x̂0 = γ·G(c) + (1 − γ)·G(c∅); 1 is the plain conditional model (one batch of 1).
    pub guidance: f32,
    /// Speech guidance γₛ in x̂0 = G(c∅∅) + γₛ·(G(c∅) − G(c∅∅)) + γ·(G(c) − G(c∅)), c∅∅ being c∅
    /// without the speech: how much more the motion follows the speech than the network alone makes
    /// it. 1 is the paper's guidance; any other value needs a network that learnt the null speech
    /// (`ModelConfig::speech_mask_prob` > 0) and [`Unconditional::Null`]. γₛ = γ costs no extra pass.
    pub speech_guidance: f32,
    pub unconditional: Unconditional,
    /// Emotion weights, one per emotion of the checkpoint.
    pub emotion: Vec<f32>,
    /// The first window's seed, normalised, `(seed_frames, features)` row-major.
    pub first_seed: Vec<f32>,
    pub seed: u64,
}

/// Progress of a generation, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    pub window: usize,
    pub windows: usize,
    pub step: usize,
    pub steps: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Model(#[from] model::Error),
    #[error(transparent)]
    Diffusion(#[from] diffusion::Error),
    #[error("{name}: {message}")]
    Input { name: &'static str, message: String },
    #[error(transparent)]
    Emotion(#[from] EmotionError),
    #[error(transparent)]
    Audio(#[from] audio::Error),
    #[error(transparent)]
    Text(#[from] text::Error),
    #[error(transparent)]
    Features(#[from] motion::features::FeatureError),
    #[error(transparent)]
    Stats(#[from] motion::stats::StatsError),
    #[error("reading statistics {path}: {source}")]
    StatsFile { path: PathBuf, source: motion::stats::StatsError },
    #[error("the time for this generation ran out")]
    Deadline,
}

impl Error {
    /// The setting at fault when the caller gave a bad one (`steps`, `eta`, `emotion`, `intensity`,
    /// `guidance`, `speech_guidance`): the message then starts with its name, for the command line to
    /// show as a flag and the service as a field.
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            Error::Diffusion(e) => Some(e.setting()),
            Error::Emotion(e) => Some(e.setting()),
            Error::Input { name: name @ ("guidance" | "speech_guidance"), .. } => Some(name),
            _ => None,
        }
    }
}

fn input_error(name: &'static str, message: String) -> Error {
    Error::Input { name, message }
}

/// Generates `cond.frames` frames of normalised motion `(frames, features)`, row-major.
pub fn generate(
    net: &dyn model::Predictor,
    cond: &Conditions<'_>,
    opts: &Options,
    progress: impl FnMut(Progress),
) -> Result<Vec<f32>, Error> {
    generate_before(net, cond, opts, None, progress)
}

/// [`generate`], giving up with [`Error::Deadline`] instead of starting a window after `deadline`.
pub fn generate_before(
    net: &dyn model::Predictor,
    cond: &Conditions<'_>,
    opts: &Options,
    deadline: Option<Instant>,
    mut progress: impl FnMut(Progress),
) -> Result<Vec<f32>, Error> {
    let config = net.config();
    let plan = WindowPlan::new(cond.frames, config.network.frames, config.network.seed_frames)?;
    check_conditions(config, cond)?;
    let mut session = Session::new(net, opts)?;
    let mut frames = Vec::with_capacity((plan.windows * plan.stride + plan.seed) * config.network.features);
    for w in 0..plan.windows {
        check_deadline(deadline)?;
        let audio = plan.slice_frames(cond.audio, cond.audio_dim, w);
        let steps = session.steps();
        frames.extend(session.window(&audio, &plan.text(cond, config, w), |step| {
            progress(Progress { window: w, windows: plan.windows, step, steps })
        })?);
    }
    frames.extend(session.finish());
    frames.truncate(plan.frames * config.network.features);
    Ok(frames)
}

fn check_deadline(deadline: Option<Instant>) -> Result<(), Error> {
    match deadline {
        Some(deadline) if Instant::now() > deadline => Err(Error::Deadline),
        _ => Ok(()),
    }
}

/// Checks the conditions' dimensions against the checkpoint.
pub fn check_conditions(config: &model::ModelConfig, cond: &Conditions<'_>) -> Result<(), Error> {
    if cond.audio_dim != config.audio.dim {
        return Err(input_error(
            "audio",
            format!(
                "features have {} dimensions, the checkpoint expects {}",
                cond.audio_dim, config.audio.dim
            ),
        ));
    }
    if cond.audio.len() != cond.frames * cond.audio_dim {
        return Err(input_error("audio", format!("{} values for {} frames", cond.audio.len(), cond.frames)));
    }
    match (cond.text, config.variant.has_text()) {
        (Some(t), true) if t.len() != cond.frames * config.text.dim => {
            let dims = t.len() / cond.frames.max(1);
            Err(input_error(
                "text",
                format!(
                    "word vectors have {dims} dimensions per frame, the checkpoint expects {}",
                    config.text.dim
                ),
            ))
        }
        (Some(_), false) => {
            Err(input_error("text", format!("the {} checkpoint has no text input", config.variant)))
        }
        _ => Ok(()),
    }
}
