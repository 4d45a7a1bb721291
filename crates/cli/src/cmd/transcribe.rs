//! `ohgesture transcribe`: speech → words with times (Whisper), and the automatic transcription that
//! `generate`, `prepare` and `serve` fall back on for text-conditioned checkpoints.

use anyhow::{bail, Context};
use asr::write::{render, OutputFormat};
use asr::{Asr, Options, Recogniser, Transcription};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The environment variable naming a Whisper model for every command.
pub const MODEL_ENV: &str = "OHGESTURE_ASR_MODEL";

#[derive(Args)]
#[command(after_help = "Examples:
  ohgesture transcribe take.wav --model whisper-base/ -o take.TextGrid
  OHGESTURE_ASR_MODEL=whisper-small/ ohgesture transcribe take.flac -o take.json --language en --json")]
pub struct TranscribeArgs {
    /// The speech (WAV or FLAC, any rate).
    speech: PathBuf,
    /// Where to write the words (atomically): .json (openai-whisper's layout), .TextGrid or .tsv; all
    /// three are read by `text align`, `generate --transcript` and `prepare`.
    #[arg(short, long)]
    output: PathBuf,
    /// A Hugging Face Whisper folder (config.json, tokenizer.json, model.safetensors), any size.
    #[arg(long, env = MODEL_ENV)]
    model: PathBuf,
    #[command(flatten)]
    decoding: Decoding,
    /// Print a summary (words, language, seconds, real-time factor) as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// How to decode, shared by every command that transcribes.
#[derive(Args, Clone)]
pub struct Decoding {
    /// The spoken language's code (en, de, …); detected from the first 30 s when absent.
    #[arg(long)]
    language: Option<String>,
    /// Seeds the samples drawn when a window falls back to a temperature above 0.
    #[arg(long, default_value_t = 0)]
    asr_seed: u64,
}

impl Decoding {
    fn options(&self) -> Options {
        Options { language: self.language.clone(), seed: self.asr_seed, ..Options::default() }
    }
}

/// `--asr-model` of `generate`, `prepare` and `serve`: used when a text-conditioned checkpoint gets
/// speech without a transcript.
#[derive(Args, Clone)]
pub struct AsrArgs {
    /// A Hugging Face Whisper folder to transcribe speech that comes without a transcript, for
    /// text-conditioned checkpoints (needs --vectors).
    #[arg(long = "asr-model", env = MODEL_ENV)]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub decoding: Decoding,
}

impl AsrArgs {
    /// The recogniser, when a model is configured.
    pub fn load(&self) -> anyhow::Result<Option<Asr>> {
        let Some(model) = &self.model else { return Ok(None) };
        Ok(Some(Asr { recogniser: load(model)?, options: self.decoding.options() }))
    }
}

fn load(model: &Path) -> anyhow::Result<Recogniser> {
    let started = Instant::now();
    let recogniser = Recogniser::load(model).with_context(|| {
        format!("loading the Whisper model {} (--asr-model / {MODEL_ENV})", model.display())
    })?;
    tracing::info!("{}: Whisper loaded in {:.1} s", model.display(), started.elapsed().as_secs_f64());
    Ok(recogniser)
}

/// Transcribes 16 kHz `samples` of `source` (for messages), with a progress bar.
pub fn transcribe(asr: &Asr, samples: &[f32], source: &Path) -> anyhow::Result<Transcription> {
    let duration_s = samples.len() as f64 / asr::mel::SAMPLE_RATE_HZ as f64;
    let bar = crate::progress::bar(duration_s.ceil() as u64, "s of speech");
    bar.set_message("transcribing");
    let t = asr.transcribe(samples, &mut |done| bar.set_position(done as u64));
    bar.finish_and_clear();
    let t = t.map_err(setting_hint).with_context(|| format!("transcribing {}", source.display()))?;
    tracing::info!(
        "{}: {} words transcribed ({}) with {}",
        source.display(),
        t.words().len(),
        t.language,
        asr.recogniser.path.display()
    );
    Ok(t)
}

/// `prepare`'s transcripts, as openai-whisper JSON.
pub struct DatasetTranscriber(pub Asr);

impl data::Transcriber for DatasetTranscriber {
    fn transcribe(&self, wav: &Path, out: &Path) -> Result<(), String> {
        let made = audio::load(wav, &audio::LoadOptions::default())
            .map_err(anyhow::Error::from)
            .and_then(|wave| transcribe(&self.0, &wave.samples, wav))
            .and_then(|t| Ok(fileio::write_atomic(out, render(&t, OutputFormat::Json).as_bytes())?));
        made.map_err(|e| format!("{e:#}"))
    }
}

/// Names the flag of an out-of-range setting.
fn setting_hint(e: asr::Error) -> anyhow::Error {
    match e.setting() {
        Some(name) => anyhow::anyhow!("{e} (see --{name})"),
        None => e.into(),
    }
}

pub fn run(args: TranscribeArgs) -> anyhow::Result<()> {
    let Some(format) = OutputFormat::from_path(&args.output) else {
        bail!("-o {}: expected a .json, .TextGrid or .tsv name", args.output.display());
    };
    let started = Instant::now();
    let asr = Asr { recogniser: load(&args.model)?, options: args.decoding.options() };
    let wave = audio::load(&args.speech, &audio::LoadOptions::default())
        .with_context(|| format!("reading {}", args.speech.display()))?;
    let decode_started = Instant::now();
    let t = transcribe(&asr, &wave.samples, &args.speech)?;
    let decode_s = decode_started.elapsed().as_secs_f64();
    fileio::write_atomic(&args.output, render(&t, format).as_bytes())
        .with_context(|| format!("writing {}", args.output.display()))?;
    if args.json {
        let summary = serde_json::json!({
            "output": args.output, "language": t.language, "words": t.words().len(), "segments": t.segments.len(),
            "text": t.text(), "seconds": t.duration_s, "transcribe_s": decode_s,
            "real_time_factor": decode_s / t.duration_s, "wall_s": started.elapsed().as_secs_f64(),
        });
        println!("{summary}");
    }
    Ok(())
}
