//! `ohgesture generate`: speech features in, a BVH of the same length out.

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use diffusion::Sampler;
use generate::{parse_emotion, Conditions, Options, Progress, Unconditional};
use indicatif::{ProgressBar, ProgressStyle};
use model::{Checkpoint, ModelConfig, Variant};
use motion::features::layout::DIMS;
use motion::features::{decode, encode_bvh, DecodeOptions, FrameRate};
use motion::stats::Stats;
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
    /// The speech (WAV or FLAC, any rate), encoded as the checkpoint was trained (its config.toml names
    /// the audio encoder: WavLM needs --wavlm, the acoustic encoder nothing).
    #[arg(long, required_unless_present = "audio_features", conflicts_with = "audio_features")]
    audio: Option<PathBuf>,
    /// WavLM weights (.safetensors, .pt, or a Hugging Face folder) for checkpoints that listen through WavLM.
    #[arg(long)]
    wavlm: Option<PathBuf>,
    /// Normalise the speech's loudness (EBU R128, −23 LUFS) first, as the peers' training audio was.
    #[arg(long)]
    loudness: bool,
    /// Audio features made elsewhere: (frames × dim) .npy at the model's frame rate (20 fps published),
    /// e.g. WavLM-Large interpolated to 20 fps. The output lasts as many frames.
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
    /// Emotion: a name (happy, sad, neutral, old, angry, relaxed) or a mix such as happy=0.7,sad=0.3.
    #[arg(long, default_value = "neutral")]
    emotion: String,
    /// Scale of the emotion weights (the peers' users pass e.g. 3 for a stronger style).
    #[arg(long, default_value_t = 1.0)]
    intensity: f32,
    /// Classifier-free guidance γ: x̂0 = γ·G(c) + (1 − γ)·G(c∅); 1 is the plain conditional model.
    #[arg(long, default_value_t = 1.0)]
    guidance: f32,
    /// Emotion interpolation: the unconditional branch keeps the seed and takes this emotion instead of
    /// c∅, so γ moves from it (γ = 0) to --emotion (γ = 1) and beyond.
    #[arg(long)]
    interpolate_from: Option<String>,
    #[arg(long, value_enum, default_value = "ddim")]
    sampler: SamplerName,
    /// Reverse steps (the schedule has 1000; fewer respaces it).
    #[arg(long, default_value_t = 50)]
    steps: usize,
    /// DDIM η: 0 deterministic, 1 as noisy as DDPM.
    #[arg(long, default_value_t = 0.0)]
    eta: f64,
    /// Random seed: the same seed gives the same motion.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start from the last frames of this BVH (ZeroEGGS skeleton) instead of the mean pose.
    #[arg(long)]
    seed_motion: Option<PathBuf>,
    /// Frames per second of the BVH written (reached by slerp).
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// Reproduce the peers' 20 → 60 fps frame repetition instead of interpolating.
    #[arg(long)]
    repeat_frames: bool,
    /// Skip the Savitzky-Golay smoothing.
    #[arg(long)]
    no_smooth: bool,
    /// Where to write the BVH (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Print a summary (frames, seconds, steps, real-time factor) as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let ckpt = Checkpoint::load(&args.checkpoint, args.variant)?;
    let stats = load_stats(args.stats.as_deref().or(ckpt.stats.as_deref()), &args.checkpoint)?;
    let config = ckpt.config.clone();
    let net = ckpt.denoiser()?;
    let audio = speech_features(&args, &config)?;
    let frames = audio.rows();
    let text = match (&args.text_features, &args.transcript, &args.vectors) {
        (Some(path), _, _) => Some(text_frames(path, frames, config.text.dim)?),
        (None, Some(transcript), Some(vectors)) => {
            Some(align_transcript(transcript, vectors, frames, &config)?)
        }
        _ => None,
    };
    if text.is_none() && config.variant.has_text() {
        tracing::warn!(
            "the {} checkpoint reads text; without --text-features it hears silence",
            config.variant
        );
    }
    let opts = options(&args, &config, &stats)?;
    let cond = Conditions { frames, audio: &audio.data, audio_dim: audio.row_len(), text: text.as_deref() };
    let bar = progress_bar(frames.div_ceil(config.network.frames - config.network.seed_frames) * opts.steps);
    let sampling = Instant::now();
    let normalised = generate::generate(&net, &cond, &opts, |p: Progress| {
        bar.set_position((p.window * p.steps + p.step) as u64);
        bar.set_message(format!("window {}/{}", p.window + 1, p.windows));
    })?;
    bar.finish_and_clear();
    let sampling_s = sampling.elapsed().as_secs_f64();
    let bvh = to_bvh(&normalised, &stats, &config, &args)?;
    bvh.write(&args.output).with_context(|| format!("writing {}", args.output.display()))?;
    let seconds = frames as f64 / config.fps;
    if args.json {
        let summary = serde_json::json!({
            "output": args.output, "frames": bvh.frames(), "fps": args.fps, "seconds": seconds,
            "model_frames": frames, "steps": opts.steps, "sampler": format!("{:?}", opts.sampler),
            "guidance": opts.guidance, "seed": opts.seed, "sampling_s": sampling_s,
            "wall_s": started.elapsed().as_secs_f64(), "real_time_factor": sampling_s / seconds,
        });
        println!("{summary}");
    }
    Ok(())
}

fn load_stats(path: Option<&Path>, checkpoint: &Path) -> anyhow::Result<Stats> {
    let Some(path) = path else {
        bail!("{}: no stats.safetensors in the checkpoint; give --stats", checkpoint.display());
    };
    let stats = Stats::load(path).with_context(|| format!("reading statistics {}", path.display()))?;
    if stats.dims() != DIMS {
        bail!("{}: statistics have {} dimensions, the gesture features {DIMS}", path.display(), stats.dims());
    }
    Ok(stats)
}

/// Audio features at the model's rate: read from --audio-features, or encoded from --audio with the
/// encoder the checkpoint names.
fn speech_features(args: &GenerateArgs, config: &ModelConfig) -> anyhow::Result<fileio::Array<f32>> {
    let (Some(path), None) = (&args.audio, &args.audio_features) else {
        let path = args.audio_features.as_deref().expect("clap requires --audio or --audio-features");
        return read_frames(path, "--audio-features");
    };
    let mut options = audio::LoadOptions::default();
    if args.loudness {
        options = options.with_loudness();
    }
    let wave = audio::load(path, &options).with_context(|| format!("reading {}", path.display()))?;
    let encoder = config.audio.encoder.as_str();
    let features = if encoder.starts_with("wavlm") {
        let Some(weights) = &args.wavlm else {
            bail!("the checkpoint listens through {encoder}: give its weights with --wavlm");
        };
        if config.fps != 20.0 {
            bail!(
                "WavLM features follow the peers' 20 fps windows; the checkpoint runs at {} fps",
                config.fps
            );
        }
        let wavlm = super::audio::load_wavlm(weights, None)?;
        wavlm.encode_motion_rate(&wave.samples, audio::wavlm::encode::Layer::Last, &mut |_, _| {})?
    } else if encoder == "acoustic" {
        audio::acoustic::encode(&wave.samples, wave.sample_rate_hz, config.fps)?
    } else {
        bail!("the checkpoint's audio encoder '{encoder}' is not one ohgesture has (wavlm-large, acoustic)");
    };
    if features.rows == 0 {
        bail!("{}: {:.3} s of speech is too short for one motion frame", path.display(), wave.duration_s());
    }
    Ok(fileio::Array::new(vec![features.rows, features.cols], features.data))
}

/// The transcript's word vectors on the motion frames (OHGesture's alignment, subword vectors for
/// unknown words when the vectors are a fastText .bin).
fn align_transcript(
    path: &Path,
    vectors: &Path,
    frames: usize,
    config: &ModelConfig,
) -> anyhow::Result<Vec<f32>> {
    let transcript = text::read_transcript(path, &text::ReadOptions::default())?;
    if !transcript.timed {
        bail!(
            "{}: the transcript has no word times; align it first (e.g. Montreal Forced Aligner)",
            path.display()
        );
    }
    let vectors = text::Vectors::open(vectors, &text::CachePolicy::Beside)?;
    if vectors.dim() != config.text.dim {
        bail!("--vectors: {} dimensions, the checkpoint expects {}", vectors.dim(), config.text.dim);
    }
    let oov = if vectors.subwords().is_some() { text::Oov::Subword } else { text::Oov::Zeros };
    let options =
        text::AlignOptions { fps: config.fps, n_frames: frames, oov, lookup: text::Lookup::Fallback };
    Ok(text::align(&transcript.words, &vectors, &options)?.data)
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

fn options(args: &GenerateArgs, config: &ModelConfig, stats: &Stats) -> anyhow::Result<Options> {
    let sampler = match args.sampler {
        SamplerName::Ddpm => Sampler::Ddpm,
        SamplerName::Ddim => Sampler::ddim(args.eta)?,
    };
    let emotion = parse_emotion(&args.emotion, &config.emotions, args.intensity)?;
    let unconditional = match &args.interpolate_from {
        Some(e2) => Unconditional::Emotion(parse_emotion(e2, &config.emotions, args.intensity)?),
        None => Unconditional::Null,
    };
    let first_seed = match &args.seed_motion {
        Some(path) => seed_from_bvh(path, config, stats)?,
        None => mean_pose_seed(stats, config.network.seed_frames)?,
    };
    Ok(Options {
        sampler,
        steps: args.steps,
        guidance: args.guidance,
        unconditional,
        emotion,
        first_seed,
        seed: args.seed,
    })
}

/// The mean pose as a real, still pose: the statistics' mean with its 6-d rotations orthonormalised and
/// every velocity zero, normalised and held for the seed frames (the peers seed with the per-dimension
/// mean, which is not a pose, G.8).
fn mean_pose_seed(stats: &Stats, seed_frames: usize) -> anyhow::Result<Vec<f32>> {
    let still = motion::features::still_pose(&stats.mean);
    let normalised = stats.normalise(&still)?;
    Ok(normalised.iter().map(|&v| v as f32).cycle().take(seed_frames * DIMS).collect())
}

/// The last seed frames of a BVH at the model's rate, normalised (the first frame repeated if short).
fn seed_from_bvh(path: &Path, config: &ModelConfig, stats: &Stats) -> anyhow::Result<Vec<f32>> {
    let bvh = Bvh::read(path, ReadOptions::default())?;
    let encoded = encode_bvh(&bvh, FrameRate::Fps(config.fps))
        .with_context(|| format!("--seed-motion {}", path.display()))?;
    let n = config.network.seed_frames;
    let rows: Vec<usize> =
        (0..n).map(|k| (encoded.frames + k).saturating_sub(n).min(encoded.frames - 1)).collect();
    let picked: Vec<f64> =
        rows.iter().flat_map(|&r| encoded.values[r * DIMS..(r + 1) * DIMS].iter().copied()).collect();
    Ok(stats.normalise(&picked)?.iter().map(|&v| v as f32).collect())
}

/// Denormalises and decodes to a BVH that lasts as long as the audio: `frames / model fps` seconds at
/// `--fps` (the last pose held for the final fraction of a model frame).
fn to_bvh(
    normalised: &[f32],
    stats: &Stats,
    config: &ModelConfig,
    args: &GenerateArgs,
) -> anyhow::Result<Bvh> {
    let values: Vec<f64> = normalised.iter().map(|&v| f64::from(v)).collect();
    let raw = stats.denormalise(&values)?;
    let opts = DecodeOptions {
        input_fps: config.fps,
        output_fps: args.fps,
        smooth: !args.no_smooth,
        repeat_frames: args.repeat_frames,
    };
    let mut bvh = decode(&raw, &opts)?;
    let want = (normalised.len() / DIMS) as f64 * args.fps / config.fps;
    let want = want.round() as usize;
    let per_frame = bvh.skeleton.channel_count();
    while bvh.frames() < want {
        let last = bvh.values[bvh.values.len() - per_frame..].to_vec();
        bvh.values.extend_from_slice(&last);
    }
    bvh.values.truncate(want.max(1) * per_frame);
    Ok(bvh)
}

fn progress_bar(total: usize) -> ProgressBar {
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} steps ({eta})")
            .expect("the template is valid")
            .progress_chars("=> "),
    );
    bar
}
