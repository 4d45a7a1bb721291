//! `ohgesture generate`: speech features in, a BVH of the same length out.

use super::checkpoint::CheckpointArgs;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use diffusion::Sampler;
use generate::{Generator, OutputOptions, Progress, Settings, Speech};
use motion::{Bvh, ReadOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
enum SamplerName {
    /// Ancestral sampling (the peers' sampler; `--steps 1000` is their exact setting).
    Ddpm,
    /// DDIM over a respaced schedule (deterministic with `--eta 0`).
    Ddim,
}

#[derive(Args)]
#[command(after_help = "Examples:
  ohgesture generate --checkpoint run/ --audio-features speech.npy --emotion happy -o out.bvh
  ohgesture generate --checkpoint model000450000.pt --stats stats/ --audio-features speech.npy \\
      --emotion happy=0.7,sad=0.3 --sampler ddpm --steps 1000 --seed 1 -o out.bvh --json")]
pub struct GenerateArgs {
    #[command(flatten)]
    checkpoint: CheckpointArgs,
    /// The speech (WAV or FLAC, any rate), encoded as the checkpoint was trained (its config.toml names
    /// the audio encoder: WavLM needs --wavlm, the acoustic encoder nothing).
    #[arg(long, required_unless_present = "audio_features", conflicts_with = "audio_features")]
    audio: Option<PathBuf>,
    /// Normalise the speech's loudness (EBU R128, −23 LUFS) first, as the peers' training audio was.
    #[arg(long)]
    loudness: bool,
    /// Audio features made elsewhere: (frames × dim) .npy at the model's frame rate (20 fps published),
    /// e.g. WavLM-Large interpolated to 20 fps, unnormalised (a checkpoint trained here normalises them
    /// with its speech statistics). The output lasts as many frames.
    #[arg(long)]
    audio_features: Option<PathBuf>,
    /// The words with their times (TextGrid, MFA CSV, TSV, Gentle/Whisper JSON, SRT, WebVTT), for
    /// text-conditioned checkpoints; needs --vectors.
    #[arg(long, requires = "vectors", conflicts_with = "text_features")]
    transcript: Option<PathBuf>,
    /// Word vectors for --transcript (fastText .vec/.bin, word2vec, GloVe); indexed once beside the file.
    #[arg(long)]
    vectors: Option<PathBuf>,
    /// Word vectors per frame made elsewhere, (frames × 300) .npy; silence where absent.
    #[arg(long)]
    text_features: Option<PathBuf>,
    #[command(flatten)]
    asr: super::transcribe::AsrArgs,
    /// Emotion: a name (happy, sad, neutral, old, angry, relaxed) or a mix such as happy=0.7,sad=0.3.
    #[arg(long, default_value_t = Settings::default().emotion)]
    emotion: String,
    /// Scale of the emotion weights (the peers' users pass e.g. 3 for a stronger style).
    #[arg(long, default_value_t = Settings::default().intensity)]
    intensity: f32,
    /// Classifier-free guidance γ: x̂0 = γ·G(c) + (1 − γ)·G(c∅); 1 is the plain conditional model.
    #[arg(long, default_value_t = Settings::default().guidance)]
    guidance: f32,
    /// Speech guidance γₛ: x̂0 = G(c∅∅) + γₛ·(G(c∅) − G(c∅∅)) + γ·(G(c) − G(c∅)), c∅∅ = c∅ without
    /// the speech; above 1 the beats follow the speech more closely. 1 is the paper's guidance; other
    /// values need a checkpoint trained with the null speech (config.toml's speech_mask_prob > 0).
    #[arg(long, default_value_t = Settings::default().speech_guidance)]
    speech_guidance: f32,
    /// Emotion interpolation: the unconditional branch keeps the seed and takes this emotion instead of
    /// c∅, so γ moves from it (γ = 0) to --emotion (γ = 1) and beyond.
    #[arg(long)]
    interpolate_from: Option<String>,
    #[arg(long, value_enum, default_value = Settings::default().sampler.name())]
    sampler: SamplerName,
    /// Reverse steps (the schedule has 1000; fewer respaces it).
    #[arg(long, default_value_t = Settings::default().steps)]
    steps: usize,
    /// DDIM η: 0 deterministic, 1 as noisy as DDPM.
    #[arg(long, default_value_t = Settings::default().sampler.eta())]
    eta: f64,
    /// Random seed: the same seed gives the same motion.
    #[arg(long, default_value_t = Settings::default().seed)]
    seed: u64,
    /// Start from the last frames of this BVH (ZeroEGGS skeleton) instead of the mean pose.
    #[arg(long)]
    seed_motion: Option<PathBuf>,
    /// Start from the masked seed (the peers' first seed) instead of the mean pose: the first window
    /// takes its posture from the emotion.
    #[arg(long, conflicts_with = "seed_motion")]
    masked_first_seed: bool,
    /// Frames per second of the BVH written (reached by slerp).
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// Reproduce the peers' 20 → 60 fps frame repetition instead of interpolating.
    #[arg(long)]
    repeat_frames: bool,
    /// Skip the Savitzky-Golay smoothing.
    #[arg(long)]
    no_smooth: bool,
    /// Where to write the BVH (atomically); a `.glb` name writes binary glTF instead, with a mannequin
    /// skinned to the skeleton (as `ohgesture export`).
    #[arg(short, long)]
    output: PathBuf,
    /// Print a summary (frames, seconds, steps, real-time factor) as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let generator = args.checkpoint.load(args.audio.is_some())?;
    let (speech, samples) = speech_features(&args, &generator)?;
    let (text, text_source) = text_input(&args, &generator, samples.as_deref(), speech.frames)?;
    let settings = settings(&args)?;
    let config = generator.config();
    let stride = config.network.frames - config.network.seed_frames;
    let bar = crate::progress::bar((speech.frames.div_ceil(stride) * settings.steps) as u64, "steps");
    let generated = generator.generate(&speech, text.as_deref(), &settings, |p: Progress| {
        bar.set_position((p.window * p.steps + p.step) as u64);
        bar.set_message(format!("window {}/{}", p.window + 1, p.windows));
    })?;
    bar.finish_and_clear();
    let output = OutputOptions { fps: args.fps, repeat_frames: args.repeat_frames, smooth: !args.no_smooth };
    let bvh = generator.to_bvh(&generated.normalised, &output)?;
    if super::export::is_glb(&args.output) {
        super::export::write(&bvh, &rig::GlbOptions::default(), &args.output)?;
    } else {
        bvh.write(&args.output).with_context(|| format!("writing {}", args.output.display()))?;
    }
    let seconds = generated.frames as f64 / generator.config().fps;
    if args.json {
        let summary = serde_json::json!({
            "output": args.output, "frames": bvh.frames(), "fps": args.fps, "seconds": seconds,
            "model_frames": generated.frames, "steps": generated.steps,
            "sampler": format!("{:?}", settings.sampler), "guidance": settings.guidance, "seed": settings.seed,
            "speech_guidance": settings.speech_guidance,
            "sampling_s": generated.sampling_s, "wall_s": started.elapsed().as_secs_f64(),
            "real_time_factor": generated.sampling_s / seconds, "text": text_source,
        });
        println!("{summary}");
    }
    Ok(())
}

/// Audio features at the model's rate: read from --audio-features, or encoded from --audio with the
/// encoder the checkpoint names (then also the 16 kHz samples).
fn speech_features(args: &GenerateArgs, generator: &Generator) -> anyhow::Result<(Speech, Option<Vec<f32>>)> {
    let (Some(path), None) = (&args.audio, &args.audio_features) else {
        let path = args.audio_features.as_deref().expect("clap requires --audio or --audio-features");
        let array = read_frames(path, "--audio-features")?;
        return Ok((Speech { frames: array.rows(), dim: array.row_len(), data: array.data }, None));
    };
    let mut options = audio::LoadOptions::default();
    if args.loudness {
        options = options.with_loudness();
    }
    let wave = audio::load(path, &options).with_context(|| format!("reading {}", path.display()))?;
    let speech = generator.encode_speech(&wave.samples).with_context(|| format!("{}", path.display()))?;
    Ok((speech, Some(wave.samples)))
}

/// The word vectors per frame, and where they came from (for `--json`): --text-features, --transcript,
/// or, for a text-conditioned checkpoint given neither, the speech transcribed with --asr-model.
fn text_input(
    args: &GenerateArgs,
    generator: &Generator,
    samples: Option<&[f32]>,
    frames: usize,
) -> anyhow::Result<(Option<Vec<f32>>, serde_json::Value)> {
    use serde_json::json;
    if let Some(path) = &args.text_features {
        return Ok((
            Some(text_frames(path, frames, generator.config().text.dim)?),
            json!({"source": "text-features"}),
        ));
    }
    if let (Some(transcript), Some(vectors)) = (&args.transcript, &args.vectors) {
        let words = text::read_transcript(transcript, &text::ReadOptions::default())?;
        let text = align_transcript(generator, &words, transcript, vectors, frames)?;
        return Ok((Some(text), json!({"source": "transcript", "path": transcript})));
    }
    if !generator.config().variant.has_text() {
        return Ok((None, json!({"source": "none"})));
    }
    let Some(asr) = args.asr.load()? else {
        tracing::warn!("this checkpoint reads text, but no transcript was given: its text input is silence (give --transcript, or --asr-model to transcribe the speech)");
        return Ok((None, json!({"source": "silence"})));
    };
    let (Some(samples), Some(vectors)) = (samples, &args.vectors) else {
        bail!(
            "--asr-model transcribes --audio into words, and words need --vectors to become the text input"
        );
    };
    let audio = args.audio.as_deref().expect("samples come from --audio");
    tracing::info!("no transcript given: transcribing {} for the text input", audio.display());
    let transcription = super::transcribe::transcribe(&asr, samples, audio)?;
    let transcript = transcription.transcript();
    let text = align_transcript(generator, &transcript, audio, vectors, frames)?;
    let source = json!({
        "source": "asr", "model": asr.recogniser.path, "language": transcription.language,
        "words": transcript.words.len(), "text": transcription.text(),
    });
    Ok((Some(text), source))
}

/// `transcript`'s word vectors on the motion frames; `source` (the transcript or the speech) for messages.
fn align_transcript(
    generator: &Generator,
    transcript: &text::Transcript,
    source: &Path,
    vectors: &Path,
    frames: usize,
) -> anyhow::Result<Vec<f32>> {
    let vectors = text::Vectors::open(vectors, &text::CachePolicy::Beside)?;
    generator.align_words(transcript, &vectors, frames).with_context(|| format!("{}", source.display()))
}

fn read_frames(path: &Path, option: &str) -> anyhow::Result<fileio::Array<f32>> {
    let array: fileio::Array<f32> = fileio::read_npy(path).with_context(|| option.to_string())?;
    if array.shape.len() != 2 || array.rows() == 0 {
        bail!("{option} {}: expected a (frames, dim) array, found shape {:?}", path.display(), array.shape);
    }
    if let Some(i) = array.data.iter().position(|v| !v.is_finite()) {
        bail!(
            "{option} {}: value {} at frame {} is not finite",
            path.display(),
            array.data[i],
            i / array.row_len()
        );
    }
    Ok(array)
}

/// Word vectors for exactly `frames` frames: a longer file is cut, a shorter one padded with silence.
fn text_frames(path: &Path, frames: usize, dim: usize) -> anyhow::Result<Vec<f32>> {
    let text = read_frames(path, "--text-features")?;
    if text.row_len() != dim {
        bail!(
            "--text-features {}: {} dimensions per frame, the checkpoint expects {dim}",
            path.display(),
            text.row_len()
        );
    }
    if text.rows() != frames {
        tracing::warn!(
            "--text-features has {} frames, the audio {frames}: cut or padded with silence",
            text.rows()
        );
    }
    let mut data = text.data;
    data.resize(frames * dim, 0.0);
    Ok(data)
}

fn settings(args: &GenerateArgs) -> anyhow::Result<Settings> {
    let sampler = match args.sampler {
        SamplerName::Ddpm => Sampler::Ddpm,
        SamplerName::Ddim => Sampler::ddim(args.eta)?,
    };
    let seed_motion = match &args.seed_motion {
        Some(path) => Some(
            Bvh::read(path, ReadOptions::default())
                .with_context(|| format!("--seed-motion {}", path.display()))?,
        ),
        None => None,
    };
    Ok(Settings {
        emotion: args.emotion.clone(),
        intensity: args.intensity,
        interpolate_from: args.interpolate_from.clone(),
        sampler,
        steps: args.steps,
        guidance: args.guidance,
        speech_guidance: args.speech_guidance,
        seed: args.seed,
        seed_motion,
        masked_first_seed: args.masked_first_seed,
        deadline: None,
    })
}
