//! `ohgesture prepare`: a ZeroEGGS-layout folder → a training dataset (crate `data`).

use anyhow::Context;
use clap::Args;
use data::{AudioEncoder, PrepareOptions, StyleMap, TextVectors};
use std::path::PathBuf;

/// The options of `ohgesture prepare` (its description is the `after_help` text).
#[derive(Args)]
#[command(
    after_help = "Takes are NNN_Style_k[_mirror]_x_r.bvh with the .wav beside them (searched recursively);
the style must be Happy, Sad, Neutral, Old, Angry or Relaxed, or be mapped with --styles; other takes
are listed and skipped. info.csv in the folder (or --info) flags the validation takes. Transcripts
with the take's name (.TextGrid, .words.tsv, .csv, .json, ...) give the text with --vectors; with
--asr-model, takes without one are transcribed into the dataset's transcripts/ folder (once).
Per-take features are cached in the dataset's cache/ folder: a second run recomputes only the takes
whose files or options changed.

Examples:
  ohgesture prepare --zeggs ZEGGS/data/clean -o dataset/ --styles Speech=Neutral --json
  ohgesture prepare --zeggs ZEGGS/data/clean -o dataset-wavlm/ --wavlm wavlm-large/ --vectors crawl-300d-2M.vec"
)]
pub struct PrepareArgs {
    /// The ZeroEGGS-layout folder.
    #[arg(long)]
    zeggs: PathBuf,
    /// The dataset folder to create or bring up to date.
    #[arg(short, long)]
    output: PathBuf,
    /// Audio through WavLM with these weights (.safetensors, .pt, or a Hugging Face folder); without it
    /// the acoustic encoder (57 values a frame).
    #[arg(long)]
    wavlm: Option<PathBuf>,
    /// Word vectors (fastText .vec/.bin, word2vec, GloVe) for the transcripts beside the takes.
    #[arg(long)]
    vectors: Option<PathBuf>,
    #[command(flatten)]
    asr: super::transcribe::AsrArgs,
    /// Other styles as emotions, e.g. `Speech=Neutral,Tired=Sad`.
    #[arg(long, default_value = "")]
    styles: String,
    /// The validation flags (default: info.csv in the --zeggs folder).
    #[arg(long)]
    info: Option<PathBuf>,
    /// Frames per window (seed frames included).
    #[arg(long, default_value_t = 88)]
    window: usize,
    /// Frames between window starts.
    #[arg(long, default_value_t = 10)]
    stride: usize,
    /// Seed frames at the start of each window.
    #[arg(long, default_value_t = 8)]
    seed_frames: usize,
    /// Motion frames per second.
    #[arg(long, default_value_t = 20.0)]
    fps: f64,
    /// Normalise the speech loudness to −23 LUFS first, as the peers' training data was.
    #[arg(long)]
    loudness: bool,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: PrepareArgs) -> anyhow::Result<()> {
    let audio = match &args.wavlm {
        Some(weights) => AudioEncoder::wavlm(super::audio::load_wavlm(weights, None)?, weights)?,
        None => AudioEncoder::Acoustic,
    };
    let vectors = match &args.vectors {
        Some(path) => Some(TextVectors::open(path).with_context(|| format!("--vectors {}", path.display()))?),
        None => None,
    };
    let mut options = PrepareOptions::new(&args.zeggs, &args.output);
    options.features.fps = args.fps;
    options.features.audio = audio;
    options.features.vectors = vectors;
    options.features.loudness = args.loudness;
    options.styles = StyleMap::parse(&args.styles)?;
    options.info = args.info;
    (options.window, options.stride, options.seed_frames) = (args.window, args.stride, args.seed_frames);
    options.jobs = args.jobs;
    options.progress = !args.json;
    if options.features.vectors.is_some() {
        let transcriber = args.asr.load()?.map(super::transcribe::DatasetTranscriber);
        options.transcriber =
            transcriber.map(|t| std::sync::Arc::new(t) as std::sync::Arc<dyn data::Transcriber>);
    }
    let report = data::prepare(&options)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        eprint!("{report}");
    }
    Ok(())
}
