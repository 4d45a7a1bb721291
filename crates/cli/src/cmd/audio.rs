//! `ohgesture audio`: frame-aligned speech features (WavLM or the cheap acoustic encoder).

use anyhow::{bail, Context};
use audio::wavlm::encode::Layer;
use audio::wavlm::{TensorMap, WavLm, WeightFiles};
use audio::{LoadOptions, Mat};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand)]
pub enum Command {
    /// Audio features per motion frame (frames × dim f32 .npy) from a WAV or FLAC file.
    ///
    /// The audio is decoded, mixed to mono and resampled to 16 kHz. WavLM follows the peers: no waveform
    /// normalisation, the last layer after the final layer norm, 4.4 s windows (219 frames) interpolated
    /// to 88 frames at 20 fps. The acoustic encoder's layout is in `audio::acoustic::LAYOUT` (57 values).
    ///
    /// Example: ohgesture audio encode take.wav -o take_wavlm.npy --encoder wavlm --weights wavlm-large/
    /// Example: ohgesture audio encode take.flac -o take_acoustic.npy --encoder acoustic --json
    Encode(EncodeArgs),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Encoder {
    /// WavLM (WavLM-Large by default), 1024 values per frame; needs --weights.
    Wavlm,
    /// Log-mel, MFCC, energy, pitch and onset strength (57 values), fast on a CPU.
    Acoustic,
}

#[derive(Args)]
pub struct EncodeArgs {
    /// The speech: WAV (8/16/24/32-bit PCM or float) or FLAC, any rate and channel count.
    input: PathBuf,
    /// Where to write the (frames × dim) float32 .npy (written atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Which encoder.
    #[arg(long, value_enum, default_value = "wavlm")]
    encoder: Encoder,
    /// WavLM weights: a .safetensors or PyTorch .pt/.bin file, or a Hugging Face folder (config.json
    /// beside model.safetensors or pytorch_model.bin). The structure comes from --config, else the
    /// cfg an original (unilm) .pt carries, else a config.json beside the weights, else WavLM-Large.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// A WavLM config.json to use instead of the one beside the weights.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Frames per second: a number (20 = the motion rate; WavLM supports only 20), or `native` for the
    /// encoder's own frames (50 Hz for WavLM, 100 Hz for acoustic) without interpolation.
    #[arg(long, default_value = "20")]
    fps: String,
    /// WavLM: write hidden state K (0 = the input of layer 0, K = the output of layer K, no final layer
    /// norm) instead of the last layer after the final layer norm.
    #[arg(long)]
    layer: Option<usize>,
    /// Normalise the loudness to −23 LUFS (EBU R128) first, as the peers' training data was.
    #[arg(long)]
    loudness: bool,
    /// Refuse audio longer than this many seconds.
    #[arg(long, default_value_t = 7200.0)]
    max_duration_s: f64,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// Frames per second of the acoustic encoder's `native` rate (10 ms hop).
const ACOUSTIC_NATIVE_FPS: f64 = 100.0;

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Encode(args) => encode(args),
    }
}

fn encode(args: EncodeArgs) -> anyhow::Result<()> {
    let native = args.fps == "native";
    let fps: Option<f64> = if native {
        None
    } else {
        let f: f64 =
            args.fps.parse().with_context(|| format!("--fps {}: expected a number or `native`", args.fps))?;
        if !(f > 0.0 && f.is_finite()) {
            bail!("--fps {}: must be positive", args.fps);
        }
        Some(f)
    };
    let mut options = LoadOptions { max_duration_s: args.max_duration_s, ..LoadOptions::default() };
    if args.loudness {
        options = options.with_loudness();
    }
    let started = Instant::now();
    let wave =
        audio::load(&args.input, &options).with_context(|| format!("reading {}", args.input.display()))?;
    let (features, out_fps) = match args.encoder {
        Encoder::Acoustic => {
            if args.layer.is_some() || args.weights.is_some() {
                bail!("--layer and --weights are WavLM options (--encoder wavlm)");
            }
            let f = fps.unwrap_or(ACOUSTIC_NATIVE_FPS);
            (audio::acoustic::encode(&wave.samples, wave.sample_rate_hz, f)?, f)
        }
        Encoder::Wavlm => encode_wavlm(&args, &wave.samples, fps)?,
    };
    if features.rows == 0 {
        bail!("{}: {:.3} s of audio is too short for one frame", args.input.display(), wave.duration_s());
    }
    let array = fileio::Array::new(vec![features.rows, features.cols], features.data);
    fileio::write_npy(&args.output, &array).with_context(|| format!("writing {}", args.output.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        let summary = serde_json::json!({
            "input": args.input,
            "output": args.output,
            "encoder": match args.encoder { Encoder::Wavlm => "wavlm", Encoder::Acoustic => "acoustic" },
            "frames": array.shape[0],
            "dim": array.shape[1],
            "fps": out_fps,
            "audio_seconds": wave.duration_s(),
            "seconds": seconds,
            "real_time_factor": wave.duration_s() / seconds.max(1e-9),
        });
        println!("{summary}");
    }
    Ok(())
}

fn encode_wavlm(args: &EncodeArgs, samples: &[f32], fps: Option<f64>) -> anyhow::Result<(Mat, f64)> {
    let Some(weights) = &args.weights else {
        bail!("--encoder wavlm needs --weights (a WavLM .safetensors/.pt file or a Hugging Face folder)");
    };
    if let Some(f) = fps {
        if f != 20.0 {
            bail!("--fps {f}: WavLM features follow the peers' 20 fps windows; use 20 or native");
        }
    }
    let model = load_wavlm(weights, args.config.as_deref())?;
    let layer = args.layer.map_or(Layer::Last, Layer::Hidden);
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("WavLM {bar:30} {pos}/{len} windows {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let result = match fps {
        Some(_) => model.encode_motion_rate(samples, layer, &mut progress).map(|m| (m, 20.0)),
        None => model.encode_native(samples, layer, &mut progress).map(|m| {
            let rate = 16_000.0 / model.config().hop_samples() as f64;
            (m, rate)
        }),
    };
    bar.finish_and_clear();
    Ok(result?)
}

/// A WavLM from safetensors (the audio crate) or a PyTorch pickle (crate `model`'s safe reader). The
/// structure is, in this order: `config`, the `cfg` an original (unilm) checkpoint carries, a
/// `config.json` beside the weights, WavLM-Large.
pub(crate) fn load_wavlm(weights: &Path, config: Option<&Path>) -> anyhow::Result<WavLm> {
    let files = WeightFiles::locate(weights, config)?;
    if !files.is_pickle() {
        return Ok(WavLm::load(weights, config)?);
    }
    let pt = model::checkpoint::read_pt_file(&files.weights)?;
    let own = pt.extras.iter().find(|(k, _)| k == "cfg").map(|(_, v)| v);
    let cfg = match (config, own) {
        (None, Some(own)) => {
            unilm_config(own).with_context(|| format!("{}: its cfg", files.weights.display()))?
        }
        _ => files.load_config()?,
    };
    let named =
        pt.tensors.into_iter().map(|(k, t)| (k, audio::wavlm::Tensor { shape: t.shape, data: t.data }));
    let mut tensors = TensorMap::from_named(&files.weights, named, audio::wavlm::NAMING)?;
    Ok(WavLm::from_tensors(cfg, &mut tensors)?)
}

/// The WavLM structure of a unilm checkpoint's pickled `cfg` dict.
fn unilm_config(cfg: &model::checkpoint::pickle::Value) -> anyhow::Result<audio::wavlm::WavLmConfig> {
    let Some(serde_json::Value::Object(map)) = pickle_json(cfg) else {
        anyhow::bail!("expected a dict of plain values");
    };
    audio::wavlm::WavLmConfig::from_unilm(&map).map_err(anyhow::Error::msg)
}

/// A pickled plain value (numbers, strings, lists, dicts with string keys) as JSON; `None` for
/// anything else.
fn pickle_json(v: &model::checkpoint::pickle::Value) -> Option<serde_json::Value> {
    use model::checkpoint::pickle::Value as P;
    use serde_json::Value as J;
    Some(match v {
        P::None => J::Null,
        P::Bool(b) => J::Bool(*b),
        P::Int(i) => J::from(*i),
        P::Float(f) => J::from(*f),
        P::Str(s) => J::String(s.clone()),
        P::Tuple(items) | P::List(items) => J::Array(items.iter().map(pickle_json).collect::<Option<_>>()?),
        P::Dict(pairs) => J::Object(
            pairs
                .iter()
                .map(|(k, v)| match k {
                    P::Str(k) => Some((k.clone(), pickle_json(v)?)),
                    _ => None,
                })
                .collect::<Option<_>>()?,
        ),
        _ => return None,
    })
}
