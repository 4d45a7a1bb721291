//! `ohgesture`: one binary that prepares data, trains, generates, evaluates, views and serves.
//!
//! Each subcommand group lives in `cmd/<group>.rs` with its clap `Args` and a `run` function; this file
//! only parses, sets up logging and turns errors into a message and a non-zero exit.

mod cmd;
mod progress;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "ohgesture", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect and rewrite BVH motion files.
    #[command(subcommand)]
    Bvh(cmd::bvh::Command),
    /// BVH ↔ the 1141-d gesture features of DiffuseStyleGesture.
    #[command(subcommand)]
    Features(cmd::features::Command),
    /// Speech features per frame: WavLM or the fast acoustic encoder.
    #[command(subcommand)]
    Audio(cmd::audio::Command),
    /// Transcripts and word vectors per frame (the OHGesture text condition).
    #[command(subcommand)]
    Text(cmd::text::Command),
    /// Speech features in, a BVH of the same length out: the main job.
    Generate(cmd::generate::GenerateArgs),
    /// Speech to words with times (Whisper): JSON, TextGrid or TSV for `--transcript` and `prepare`.
    Transcribe(cmd::transcribe::TranscribeArgs),
    /// Run the denoiser once on an .npz of inputs (x, t, seed, style, audio[, text]).
    Denoise(cmd::model::DenoiseArgs),
    /// A BVH as binary glTF (.glb): skeleton, animation and a skinned mannequin, for Unity, Unreal, Blender.
    Export(cmd::export::ExportArgs),
    /// Motion of one humanoid skeleton onto another (Mixamo, Unreal, CMU, SMPL-X, VRM, or a map).
    Retarget(cmd::retarget::RetargetArgs),
    /// Turn a PyTorch .pt (or safetensors) checkpoint into a checkpoint folder.
    Convert(cmd::model::ConvertArgs),
    /// Build a training dataset from a ZeroEGGS-layout folder: features, statistics, windows (incremental).
    Prepare(cmd::prepare::PrepareArgs),
    /// Evaluate generated motion against reference motion (metrics, report), or `eval frechet A B`.
    Eval(cmd::eval::Args),
    /// Write the synthetic speech-and-gesture corpus (ZeroEGGS layout, six emotions, no downloads).
    Corpus(cmd::corpus::Args),
    /// The whole system on a built-in synthetic corpus: prepare, train, generate, evaluate (no downloads).
    Demo(cmd::demo::DemoArgs),
    /// Train a model on a prepared dataset (resumable; the run folder is a checkpoint).
    Train(cmd::train::TrainArgs),
    /// The browser viewer on a motion (and its speech, and a reference beside it).
    View(cmd::serve::ViewArgs),
    /// The gesture service: HTTP and WebSocket generation with the viewer.
    Serve(cmd::serve::ServeArgs),
}

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    init_logging(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Bvh(c) => cmd::bvh::run(c),
        Command::Features(c) => cmd::features::run(c),
        Command::Audio(c) => cmd::audio::run(c),
        Command::Text(c) => cmd::text::run(c),
        Command::Generate(a) => cmd::generate::run(a),
        Command::Transcribe(a) => cmd::transcribe::run(a),
        Command::Denoise(a) => cmd::model::denoise(a),
        Command::Convert(a) => cmd::model::convert(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Retarget(a) => cmd::retarget::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Prepare(a) => cmd::prepare::run(a),
        Command::Corpus(a) => cmd::corpus::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::View(a) => cmd::serve::view(a),
        Command::Serve(a) => cmd::serve::serve(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", as_flags(&err));
            ExitCode::FAILURE
        }
    }
}

/// `{err:#}`, with the libraries' settings (`steps 0: …`) named as the flags that set them
/// (`--steps 0: …`): every setting error's message starts with the setting's name.
fn as_flags(err: &anyhow::Error) -> String {
    let setting = |e: &(dyn std::error::Error + 'static)| {
        e.downcast_ref::<generate::Error>().and_then(generate::Error::setting).is_some()
            || e.downcast_ref::<diffusion::Error>().is_some()
            || e.downcast_ref::<generate::EmotionError>().is_some()
            || e.downcast_ref::<data::Error>().and_then(data::Error::setting).is_some()
            || e.downcast_ref::<audio::Error>().and_then(audio::Error::setting).is_some()
            || e.downcast_ref::<motion::features::FeatureError>()
                .and_then(motion::features::FeatureError::setting)
                .is_some()
    };
    // An error that a setting would resolve (which TextGrid tier holds the words, listening beyond
    // loopback) names its flag.
    let resolved_by = |e: &(dyn std::error::Error + 'static)| {
        e.downcast_ref::<text::Error>()
            .and_then(text::Error::setting)
            .or_else(|| e.downcast_ref::<serve::ListenError>()?.setting())
    };
    let parts: Vec<String> = err
        .chain()
        .map(|e| match resolved_by(e) {
            _ if setting(e) => as_flag(&e.to_string()),
            Some(flag) => format!("{e} (see --{flag})"),
            None => e.to_string(),
        })
        .collect();
    parts.join(": ")
}

/// A setting's error (`speech_guidance: 2 needs …`) with the setting spelt as its flag
/// (`--speech-guidance: 2 needs …`).
fn as_flag(message: &str) -> String {
    match message.split_once([' ', ':']) {
        Some((name, _)) => format!("--{}{}", name.replace('_', "-"), &message[name.len()..]),
        None => format!("--{message}"),
    }
}

/// `ohgesture … --json | head` ends quietly when the reader closes the pipe, as Unix tools do (Rust
/// ignores SIGPIPE, which turns a closed stdout into a panic in `println!`).
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn init_logging(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_target(false).init();
}

#[cfg(test)]
mod tests {
    /// clap's own checks of every subcommand (names used twice, conflicting defaults), which otherwise
    /// fire only when the subcommand is run.
    #[test]
    fn the_command_line_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
