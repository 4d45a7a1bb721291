//! `ohgesture bvh`: inspect and rewrite BVH motion files.

use anyhow::Context;
use clap::Subcommand;
use motion::{Bvh, ReadOptions};
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum Command {
    /// Print the skeleton (joints, parents, channels, offsets) and timing of a BVH file.
    #[command(after_help = "Example:\n  ohgesture bvh info take.bvh --json")]
    Info {
        /// The BVH file to read.
        file: PathBuf,
        /// Print JSON on stdout: {"joints":[{"name","parent","channels","offset"}…],"frames","frame_time","duration_s"}.
        #[arg(long)]
        json: bool,
        /// Accept a `Frames:` count larger than the motion lines present (read what is there, warn).
        /// Lines beyond the count are always left, with a warning.
        #[arg(long)]
        lenient: bool,
    },
    /// Rewrite a BVH file canonically (tabs, six decimals), optionally resampled to another frame rate.
    #[command(after_help = "Example:\n  ohgesture bvh convert in.bvh out.bvh --fps 30")]
    Convert {
        /// The BVH file to read.
        input: PathBuf,
        /// Where to write the canonical BVH (written atomically).
        output: PathBuf,
        /// Resample to this many frames per second (slerp for rotations, linear for positions).
        #[arg(long)]
        fps: Option<f64>,
        /// Accept a `Frames:` count larger than the motion lines present (read what is there, warn).
        /// Lines beyond the count are always left, with a warning.
        #[arg(long)]
        lenient: bool,
    },
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Info { file, json, lenient } => info(&file, json, lenient),
        Command::Convert { input, output, fps, lenient } => convert(&input, &output, fps, lenient),
    }
}

fn read(path: &Path, lenient: bool) -> anyhow::Result<Bvh> {
    Ok(Bvh::read(path, ReadOptions { lenient })?)
}

/// The `bvh info --json` document.
fn info_json(bvh: &Bvh) -> serde_json::Value {
    let joints = &bvh.skeleton.joints;
    let joints: Vec<_> = joints
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "parent": j.parent.map(|p| joints[p].name.as_str()),
                "channels": j.channels.iter().map(|c| c.name()).collect::<Vec<_>>(),
                "offset": j.offset.to_array(),
            })
        })
        .collect();
    json!({
        "joints": joints,
        "frames": bvh.frames(),
        "frame_time": bvh.frame_time_s,
        "duration_s": bvh.duration_s(),
    })
}

fn info(path: &Path, as_json: bool, lenient: bool) -> anyhow::Result<()> {
    let bvh = read(path, lenient)?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&info_json(&bvh))?);
        return Ok(());
    }
    let joints = &bvh.skeleton.joints;
    println!("{}", path.display());
    println!(
        "  {} joints, {} End Sites, {} channels per frame",
        joints.len(),
        bvh.skeleton.end_sites().len(),
        bvh.skeleton.channel_count()
    );
    println!(
        "  {} frames, frame time {} s ({:.3} fps), duration {:.3} s",
        bvh.frames(),
        bvh.frame_time_s,
        bvh.fps(),
        bvh.duration_s()
    );
    for j in joints {
        let parent = j.parent.map_or("-", |p| joints[p].name.as_str());
        let channels: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
        println!("  {:<28} parent {:<28} {}", j.name, parent, channels.join(" "));
    }
    Ok(())
}

fn convert(input: &Path, output: &Path, fps: Option<f64>, lenient: bool) -> anyhow::Result<()> {
    let bvh = read(input, lenient)?;
    let out = match fps {
        Some(fps) => {
            bvh.resample(fps).with_context(|| format!("resampling {} to {fps} fps", input.display()))?
        }
        None => bvh,
    };
    out.write(output)?;
    tracing::info!("wrote {} ({} frames at {:.3} fps)", output.display(), out.frames(), out.fps());
    Ok(())
}
