//! `ohgesture view` (the browser viewer on a motion) and `ohgesture serve` (the gesture service).

use super::checkpoint::CheckpointArgs;
use anyhow::Context;
use clap::Args;
use serve::{Limits, Service, ViewFiles};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

#[derive(Args)]
#[command(after_help = "Examples:
  ohgesture view out.bvh --audio speech.wav
  ohgesture view out.bvh --compare reference.bvh --emotion happy --addr 127.0.0.1:8000 --open
  ohgesture view out.bvh --audio speech.wav --html out.html   (one file that opens from disk)
  ohgesture view out.bvh --audio speech.wav --character my_avatar.glb")]
pub struct ViewArgs {
    /// The motion to show (BVH).
    motion: PathBuf,
    /// The speech to play in sync (WAV, FLAC, anything the browser plays).
    #[arg(long)]
    audio: Option<PathBuf>,
    /// A reference motion shown beside it (BVH).
    #[arg(long)]
    compare: Option<PathBuf>,
    /// The emotion label shown.
    #[arg(long)]
    emotion: Option<String>,
    /// Play the motion on this character (.glb with a skinned humanoid: Mixamo, Unreal, VRM, …)
    /// instead of the mannequin.
    #[arg(long)]
    character: Option<PathBuf>,
    /// Where to listen; port 0 picks a free port.
    #[arg(long, default_value = "127.0.0.1:0")]
    addr: SocketAddr,
    /// Listen on a non-loopback address too.
    #[arg(long)]
    public: bool,
    /// Open the page in the default browser (xdg-open).
    #[arg(long)]
    open: bool,
    /// Write the page, with three.js and the files inline, to this HTML file instead of serving it.
    #[arg(long, value_name = "FILE")]
    html: Option<PathBuf>,
    /// Print the URL as JSON ({"url": ..}).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
#[command(after_help = "Examples:
  ohgesture serve --checkpoint run/
  ohgesture serve --checkpoint model.pt --stats stats/ --wavlm wavlm-large/ --addr 127.0.0.1:8080 --queue 8
  curl -F audio=@speech.wav -F emotion=happy -F steps=20 http://127.0.0.1:8080/v1/generate -o out.bvh")]
pub struct ServeArgs {
    #[command(flatten)]
    checkpoint: CheckpointArgs,
    /// Word vectors for uploaded transcripts (text-conditioned checkpoints).
    #[arg(long)]
    vectors: Option<PathBuf>,
    #[command(flatten)]
    asr: super::transcribe::AsrArgs,
    /// Where to listen; port 0 picks a free port.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// Listen on a non-loopback address too.
    #[arg(long)]
    public: bool,
    /// Jobs admitted at once (running or waiting, streams included); more get 503 with Retry-After.
    #[arg(long, default_value_t = 4)]
    queue: usize,
    /// Generations running at once.
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// Largest request body, in MiB.
    #[arg(long, default_value_t = 16.0)]
    max_body_mb: f64,
    /// Longest speech per request or stream, in seconds.
    #[arg(long, default_value_t = 60.0)]
    max_seconds: f64,
    /// Wall time per request, in seconds (504 past it).
    #[arg(long, default_value_t = 120.0)]
    timeout_s: f64,
    /// Most reverse steps a request may ask for.
    #[arg(long, default_value_t = 1000)]
    max_steps: usize,
    /// Time a request body may take to arrive, in seconds (408 past it).
    #[arg(long, default_value_t = 30.0)]
    body_timeout_s: f64,
    /// Seconds a stream client may send nothing while it still owes speech (then an error frame).
    #[arg(long, default_value_t = 30.0)]
    stream_idle_s: f64,
    /// Wall time per stream, in seconds from its opening (then an error frame).
    #[arg(long, default_value_t = 300.0)]
    stream_timeout_s: f64,
    /// Seconds a client has to send a request's head (request line and headers), from connecting or
    /// from its previous response; the connection is closed past it.
    #[arg(long, default_value_t = 30.0)]
    head_timeout_s: f64,
    /// Seconds a refused client is told to wait (Retry-After).
    #[arg(long, default_value_t = 2)]
    retry_after_s: u32,
    /// Print the URL as JSON ({"url": ..}).
    #[arg(long)]
    json: bool,
}

pub fn view(args: ViewArgs) -> anyhow::Result<()> {
    let mut files =
        ViewFiles::read(&args.motion, args.compare.as_deref(), args.audio.as_deref(), args.emotion)?;
    if let Some(character) = &args.character {
        files = files.with_character(character)?;
    }
    if let Some(html) = &args.html {
        fileio::write_atomic(html, files.standalone_html().as_bytes())?;
        eprintln!("wrote {}: open it in a browser", html.display());
        return Ok(());
    }
    let (json, open) = (args.json, args.open);
    serve::serve_blocking(args.addr, args.public, files.app(), |addr| announce(addr, json, open))?;
    Ok(())
}

pub fn serve(args: ServeArgs) -> anyhow::Result<()> {
    // The limits first: a bad flag fails before the checkpoint is loaded.
    let limits = Limits {
        max_body_bytes: (args.max_body_mb * 1024.0 * 1024.0) as usize,
        max_seconds: args.max_seconds,
        timeout: seconds(args.timeout_s, "--timeout-s")?,
        max_steps: args.max_steps,
        body_timeout: seconds(args.body_timeout_s, "--body-timeout-s")?,
        stream_idle: seconds(args.stream_idle_s, "--stream-idle-s")?,
        stream_timeout: seconds(args.stream_timeout_s, "--stream-timeout-s")?,
        head_timeout: seconds(args.head_timeout_s, "--head-timeout-s")?,
    };
    let generator = args.checkpoint.load(true)?;
    let vectors = match &args.vectors {
        Some(path) => Some(Arc::new(
            text::Vectors::open(path, &text::CachePolicy::Beside)
                .with_context(|| format!("--vectors {}", path.display()))?,
        )),
        None => None,
    };
    let asr = match (&vectors, generator.config().variant.has_text()) {
        (Some(_), true) => args.asr.load()?.map(Arc::new),
        _ => None,
    };
    let service = Service {
        generator: Arc::new(generator),
        vectors,
        asr,
        queue: serve::queue::Queue::new(args.queue, args.workers, args.retry_after_s),
        limits,
    };
    let json = args.json;
    serve::serve_blocking(args.addr, args.public, service.app(), |addr| announce(addr, json, false))?;
    Ok(())
}

/// A positive time limit from a flag's seconds.
fn seconds(value: f64, flag: &'static str) -> anyhow::Result<Duration> {
    match Duration::try_from_secs_f64(value) {
        Ok(d) if !d.is_zero() => Ok(d),
        _ => anyhow::bail!("{flag} {value}: expected a positive number of seconds"),
    }
}

/// Prints the URL on stdout (the first line a script reads) and opens it if asked.
fn announce(addr: SocketAddr, json: bool, open: bool) {
    let url = format!("http://{addr}/");
    if json {
        println!("{}", serde_json::json!({ "url": url }));
    } else {
        println!("{url}");
    }
    if open {
        if let Err(e) = std::process::Command::new("xdg-open").arg(&url).spawn() {
            tracing::warn!("could not open a browser (xdg-open: {e}); open {url} yourself");
        }
    }
}
