//! `ohgesture corpus`: writes the synthetic speech-and-gesture corpus (ZeroEGGS layout) that `prepare`
//! and `demo` use, with no downloads.

use anyhow::Context;
use clap::Args as ClapArgs;
use std::path::PathBuf;
use std::time::Instant;

/// Write a deterministic synthetic corpus: speech (WAV), transcripts (TextGrid), word vectors and
/// motion (BVH, 60 fps, ZeroEGGS skeleton) in six emotions, with beat gestures on the stressed syllables;
/// the layout is in `after_help`.
#[derive(ClapArgs)]
#[command(
    after_help = "Writes NNN_<Style>_<k>_x_1_0.{bvh,wav,TextGrid} per take (six emotions; the last take of \
each is flagged validation in info.csv), vectors.vec and corpus.json (configuration and ground truth: words, \
stressed syllables, phrases). The same options always give the same bytes.

Example:
  ohgesture corpus -o data/synthetic --takes-per-emotion 8 --seconds 20"
)]
pub struct Args {
    /// Output folder (created; an existing one must be empty or hold a corpus, which is regenerated).
    #[arg(short, long)]
    output: PathBuf,
    /// Seed of everything.
    #[arg(long, default_value_t = corpus::CorpusConfig::default().seed)]
    seed: u64,
    /// Takes of each emotion (the last one of each is the validation take when there are two or more).
    #[arg(long, default_value_t = corpus::CorpusConfig::default().takes_per_emotion)]
    takes_per_emotion: usize,
    /// Length of every take, seconds (at least 5).
    #[arg(long, default_value_t = corpus::CorpusConfig::default().take_seconds)]
    seconds: f64,
    /// Dimension of the word vectors in vectors.vec.
    #[arg(long, default_value_t = corpus::CorpusConfig::default().vector_dim)]
    vector_dim: usize,
    /// Speak each take in the prosody of a random emotion, independent of its gesture emotion, so that
    /// the label is the only cue to the gesture style (what `demo` trains on).
    #[arg(long)]
    independent_voices: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let config = corpus::CorpusConfig {
        seed: args.seed,
        takes_per_emotion: args.takes_per_emotion,
        take_seconds: args.seconds,
        vector_dim: args.vector_dim,
        independent_voices: args.independent_voices,
    };
    let bar = crate::progress::bar(0, "takes");
    bar.set_message("corpus");
    let started = Instant::now();
    let summary = corpus::write(&config, &args.output, &bar)
        .with_context(|| format!("writing the corpus into {}", args.output.display()))?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        let out = serde_json::json!({ "summary": summary, "config": config, "elapsed_s": seconds });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} takes ({} for validation, {:.0} s of speech, {} words, {} stressed syllables) in {} ({seconds:.1} s)",
            summary.takes,
            summary.validation_takes,
            summary.total_seconds,
            summary.words,
            summary.stresses,
            summary.out_dir.display()
        );
    }
    Ok(())
}
