//! `ohgesture text`: transcripts and word vectors per frame (OHGesture's text condition).

use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;
use text::{AlignOptions, CachePolicy, Format, Lookup, Oov, ReadOptions, Transcript, Vectors};

#[derive(Subcommand)]
pub enum Command {
    /// Word vectors per motion frame (frames × dim f32 .npy) from a timed transcript.
    ///
    /// Frames int(start·fps) .. int(end·fps) of each word get its vector; later words overwrite
    /// earlier ones, silence is zero. The vector file is indexed once into `<file>.ohgcache`.
    ///
    /// Example: ohgesture text align take.TextGrid --vectors crawl-300d-2M.vec --frames 2400 -o take.npy
    Align(AlignArgs),
    /// List the words of a transcript with their times (seconds).
    ///
    /// Example: ohgesture text words take.TextGrid --json
    Words {
        #[command(flatten)]
        transcript: TranscriptArgs,
        /// Print JSON on stdout instead of `start<TAB>end<TAB>word` lines.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args)]
pub struct TranscriptArgs {
    /// TextGrid, MFA CSV, `start end word` TSV, Gentle/Whisper/WhisperX JSON, SRT, WebVTT or .lab.
    transcript: PathBuf,
    /// TextGrid tier to read (default: `words`, `word` or MFA's `<speaker> - words`).
    #[arg(long)]
    tier: Option<String>,
    /// Force the format (textgrid, csv, tsv, json, srt, vtt, plain) instead of detecting it.
    #[arg(long)]
    format: Option<Format>,
}

#[derive(Args)]
pub struct AlignArgs {
    #[command(flatten)]
    transcript: TranscriptArgs,
    /// Word vectors: fastText .vec or .bin, word2vec text or binary, GloVe text.
    #[arg(long)]
    vectors: PathBuf,
    /// Number of frames, from the audio (OHGesture: len(wav_16k)·fps // 16000).
    #[arg(long, required_unless_present = "duration", conflicts_with = "duration")]
    frames: Option<usize>,
    /// Audio duration in seconds instead of --frames (frames = floor(duration·fps)).
    #[arg(long)]
    duration: Option<f64>,
    /// Motion frames per second.
    #[arg(long, default_value_t = 20.0)]
    fps: f64,
    /// Unknown words: zeros (OHGesture; default for text vectors) or fastText subword n-grams
    /// (default with a .bin).
    #[arg(long, value_enum)]
    oov: Option<OovArg>,
    /// lower: word.lower() only (OHGesture); fallback: then contractions expanded and punctuation
    /// stripped; normalised: always normalised.
    #[arg(long, value_enum, default_value_t = LookupArg::Fallback)]
    lookup: LookupArg,
    /// Spread the words of a transcript without times (.lab, .txt) over the frames by character length.
    #[arg(long)]
    spread_untimed: bool,
    /// Keep the vector index cache in this folder instead of beside the vector file.
    #[arg(long, conflicts_with = "no_cache")]
    cache_dir: Option<PathBuf>,
    /// Index the vectors in memory and write no cache.
    #[arg(long)]
    no_cache: bool,
    /// Output .npy (frames × dim, f32), written atomically.
    #[arg(short, long)]
    output: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum OovArg {
    Zeros,
    Subword,
}

#[derive(Clone, Copy, ValueEnum)]
enum LookupArg {
    Lower,
    Fallback,
    Normalised,
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Words { transcript, json } => words(&transcript, json),
        Command::Align(args) => align(&args),
    }
}

fn read(t: &TranscriptArgs) -> anyhow::Result<Transcript> {
    let options = ReadOptions { format: t.format, tier: t.tier.clone() };
    Ok(text::read_transcript(&t.transcript, &options)?)
}

fn words(t: &TranscriptArgs, json: bool) -> anyhow::Result<()> {
    let transcript = read(t)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&transcript)?);
        return Ok(());
    }
    for w in &transcript.words {
        if transcript.timed {
            println!("{}\t{}\t{}", w.start_s, w.end_s, w.label);
        } else {
            println!("{}", w.label);
        }
    }
    Ok(())
}

fn align(args: &AlignArgs) -> anyhow::Result<()> {
    let n_frames = match (args.frames, args.duration) {
        (Some(n), _) => n,
        (None, Some(d)) if d.is_finite() && d >= 0.0 => (d * args.fps) as usize,
        (None, d) => bail!("--duration must be a number of seconds ≥ 0, not {d:?}"),
    };
    let mut transcript = read(&args.transcript)?;
    if !transcript.timed {
        if !args.spread_untimed {
            bail!(
                "{}: a plain transcript has no times; align it first (e.g. Montreal Forced Aligner) or pass \
                 --spread-untimed to share the {n_frames} frames among its words by character length",
                args.transcript.transcript.display()
            );
        }
        transcript.spread_over(n_frames as f64 / args.fps);
    }
    let policy = match (&args.cache_dir, args.no_cache) {
        (_, true) => CachePolicy::Memory,
        (Some(d), false) => CachePolicy::Dir(d.clone()),
        (None, false) => CachePolicy::Beside,
    };
    let vectors = Vectors::open(&args.vectors, &policy)?;
    let oov = match args.oov {
        Some(OovArg::Zeros) => Oov::Zeros,
        Some(OovArg::Subword) => Oov::Subword,
        None if vectors.subwords().is_some() => Oov::Subword,
        None => Oov::Zeros,
    };
    let lookup = match args.lookup {
        LookupArg::Lower => Lookup::Lower,
        LookupArg::Fallback => Lookup::Fallback,
        LookupArg::Normalised => Lookup::Normalised,
    };
    let options = AlignOptions { fps: args.fps, n_frames, oov, lookup };
    let aligned = text::align(&transcript.words, &vectors, &options)
        .with_context(|| format!("aligning {}", args.transcript.transcript.display()))?;
    let array = fileio::Array::new(vec![aligned.n_frames, aligned.dim], aligned.data.clone());
    fileio::write_npy(&args.output, &array)?;
    if args.json {
        let summary = serde_json::json!({
            "output": args.output,
            "frames": aligned.n_frames,
            "dim": aligned.dim,
            "fps": args.fps,
            "words": aligned.words,
            "frames_with_text": aligned.frames_with_text,
            "oov_count": aligned.oov_words.len(),
            "oov_words": aligned.oov_words,
            "reordered": transcript.reordered,
            "overlapping": transcript.overlapping,
            "transcript_format": transcript.format,
            "vectors_format": vectors.format(),
            "vectors_cache": vectors.cache_path(),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
