//! `ohgesture features`: BVH ↔ the 1141-d DiffuseStyleGesture gesture features.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use fileio::Array;
use motion::features::layout::DIMS;
use motion::features::peer_text::write_peer_text;
use motion::features::{decode, encode_bvh, DecodeOptions, FrameRate};
use motion::stats::Stats;
use motion::{Bvh, ReadOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand)]
pub enum Command {
    /// BVH of the ZeroEGGS skeleton → (frames × 1141) float32 .npy, in DiffuseStyleGesture's layout.
    ///
    /// Joints are matched by name (3 or 6 channels per joint). `--fps 20` on a 60 fps file takes every
    /// third frame as DSG does; a rate that does not divide the file's is reached by slerp (warned).
    ///
    /// Example: ohgesture features encode take.bvh -o take.npy --fps 20 --stats checkpoint/
    Encode(EncodeArgs),
    /// (frames × 1141) .npy → BVH: denormalise, Savitzky-Golay (15, 2), rotations from 6-d, root rebuilt.
    ///
    /// The output rate is reached by slerp; `--repeat-frames` instead reproduces DSG exactly (frames
    /// repeated, root rotation not normalised, their `bvh.save` text).
    ///
    /// Example: ohgesture features decode sample.npy -o sample.bvh --stats checkpoint/ --fps 60
    Decode(DecodeArgs),
}

#[derive(Args)]
pub struct EncodeArgs {
    /// The BVH file.
    input: PathBuf,
    /// Where to write the (frames × 1141) float32 .npy (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Frames per second, or `native` for the file's own frames.
    #[arg(long, default_value = "20")]
    fps: String,
    /// Normalise with these statistics: stats.safetensors, a *mean*.npz beside its *std*.npz, or a
    /// folder holding either.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Accept a `Frames:` count larger than the motion lines present (read what is there, warn).
    #[arg(long)]
    lenient: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct DecodeArgs {
    /// The (frames × 1141) .npy (float32 or float64).
    input: PathBuf,
    /// Where to write the BVH (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Denormalise with these statistics (as for `encode`); without it the input is taken as raw features.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Frames per second of the BVH written.
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// Frames per second of the input features.
    #[arg(long, default_value_t = 20.0)]
    input_fps: f64,
    /// Skip the Savitzky-Golay smoothing.
    #[arg(long)]
    no_smooth: bool,
    /// Reproduce DSG: repeat each frame fps/input-fps times, keep the root rotation unnormalised, write
    /// their text layout.
    #[arg(long)]
    repeat_frames: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Encode(args) => encode(args),
        Command::Decode(args) => decode_cmd(args),
    }
}

fn load_stats(path: &Path) -> anyhow::Result<Stats> {
    let stats = Stats::load(path).with_context(|| format!("reading statistics {}", path.display()))?;
    if stats.dims() != DIMS {
        bail!("{}: statistics have {} dims, the features {DIMS}", path.display(), stats.dims());
    }
    Ok(stats)
}

fn encode(args: EncodeArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let rate = match args.fps.as_str() {
        "native" => FrameRate::Native,
        s => FrameRate::Fps(s.parse().with_context(|| format!("--fps {s}: expected a number or `native`"))?),
    };
    let bvh = Bvh::read(&args.input, ReadOptions { lenient: args.lenient })?;
    let encoded = encode_bvh(&bvh, rate).with_context(|| format!("{}", args.input.display()))?;
    let values = match &args.stats {
        Some(path) => load_stats(path)?.normalise(&encoded.values)?,
        None => encoded.values,
    };
    let array = Array::new(vec![encoded.frames, DIMS], values.iter().map(|&x| x as f32).collect());
    fileio::write_npy(&args.output, &array)?;
    if args.json {
        let summary = serde_json::json!({
            "input": args.input, "output": args.output, "frames": encoded.frames, "dims": DIMS,
            "fps": encoded.fps, "normalised": args.stats.is_some(), "seconds": start.elapsed().as_secs_f64(),
        });
        println!("{summary}");
    }
    Ok(())
}

fn decode_cmd(args: DecodeArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let input: Array<f64> = fileio::read_npy(&args.input)?;
    if input.shape.len() != 2 || input.shape[1] != DIMS {
        bail!("{}: shape {:?}, expected (frames, {DIMS})", args.input.display(), input.shape);
    }
    let frames = match &args.stats {
        Some(path) => load_stats(path)?.denormalise(&input.data)?,
        None => input.data,
    };
    let opts = DecodeOptions {
        input_fps: args.input_fps,
        output_fps: args.fps,
        smooth: !args.no_smooth,
        repeat_frames: args.repeat_frames,
    };
    let bvh = decode(&frames, &opts).with_context(|| format!("{}", args.input.display()))?;
    if args.repeat_frames {
        write_peer_text(&bvh, &args.output)?;
    } else {
        bvh.write(&args.output)?;
    }
    if args.json {
        let summary = serde_json::json!({
            "input": args.input, "output": args.output, "frames_in": input.shape[0], "frames_out": bvh.frames(),
            "fps": args.fps, "smoothed": opts.smooth, "repeat_frames": opts.repeat_frames,
            "seconds": start.elapsed().as_secs_f64(),
        });
        println!("{summary}");
    }
    Ok(())
}
