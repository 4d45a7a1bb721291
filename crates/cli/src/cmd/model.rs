//! `ohgesture denoise` (one network evaluation) and `ohgesture convert` (a checkpoint into a folder).

use anyhow::{bail, Context};
use clap::Args;
use model::{Checkpoint, DeviceSpec, InputArrays, Variant, Workspace};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
#[command(
    after_help = "Example:\n  ohgesture denoise --checkpoint model000450000.pt --inputs case.npz -o out.npz --json"
)]
pub struct DenoiseArgs {
    /// A `.pt` or `.safetensors` state dict (DSG or OHGesture names) or a checkpoint folder.
    #[arg(long)]
    checkpoint: PathBuf,
    /// dsg, ohgesture or ohgesture-compat; overrides what the checkpoint implies.
    #[arg(long)]
    variant: Option<Variant>,
    /// An `.npz` with x (B,features,1,F), t (B,), seed (B,features,1,seed_frames), style (B,emotions),
    /// audio (B,F,audio_dim), for text variants text (B,F,text_dim), optionally mask_local (B,F) bool.
    #[arg(long)]
    inputs: PathBuf,
    /// Where to write `out` (x̂0 with the condition) and `out_uncond` (x̂0 with seed and emotion masked, c∅).
    #[arg(short, long)]
    output: PathBuf,
    /// Where the network runs: cpu (the hand-written network), flex (burn's CPU backend, the reference
    /// network; a build with `--features burn`), wgpu or wgpu:N (a GPU; `--features wgpu`).
    #[arg(long, default_value = "cpu")]
    device: DeviceSpec,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
#[command(
    after_help = "Example:\n  ohgesture convert model000450000.pt -o checkpoints/dsg --stats fixtures/zeggs/dsg_zeggs_mean_1141.npz"
)]
pub struct ConvertArgs {
    /// The `.pt` or `.safetensors` state dict (or a checkpoint folder) to convert.
    input: PathBuf,
    /// The checkpoint folder to write (model.safetensors, config.toml, stats.safetensors).
    #[arg(short, long)]
    output: PathBuf,
    /// Normalisation statistics to include: stats.safetensors, a *mean*.npz beside its *std*.npz, or a
    /// folder holding either.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// dsg, ohgesture or ohgesture-compat; overrides what the key names imply.
    #[arg(long)]
    variant: Option<Variant>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

pub fn denoise(args: DenoiseArgs) -> anyhow::Result<()> {
    let ckpt = Checkpoint::load(&args.checkpoint, args.variant)?;
    let variant = ckpt.config.variant;
    let net = ckpt.predictor(args.device)?;
    let arrays = InputArrays::read_npz(&args.inputs)?;
    let batch = arrays.batch();
    let pair = arrays.doubled();
    let uncond: Vec<bool> = (0..2 * batch).map(|i| i >= batch).collect();
    let start = Instant::now();
    let mut out = vec![0f32; pair.x.data.len()];
    let misfit = || format!("{}: inputs do not fit the {variant} network", args.inputs.display());
    let inputs = pair.inputs().with_context(misfit)?;
    net.predict(&inputs, &uncond, &mut Workspace::default(), &mut out).with_context(misfit)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let (cond, null) = out.split_at(arrays.x.data.len());
    write_npz(&args.output, &arrays.x.shape, &[("out", cond), ("out_uncond", null)])?;
    if args.json {
        let summary = serde_json::json!({
            "variant": variant.to_string(), "device": args.device.to_string(), "batch": batch, "frames": arrays.frames(),
            "output": args.output, "arrays": ["out", "out_uncond"], "milliseconds": ms,
        });
        println!("{summary}");
    }
    Ok(())
}

/// Writes f32 arrays of one shape as an uncompressed `.npz`, atomically.
fn write_npz(path: &Path, shape: &[usize], arrays: &[(&str, &[f32])]) -> anyhow::Result<()> {
    use npyz::WriterBuilder;
    let shape: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
    fileio::write_atomic_with(path, |w| {
        let mut npz = npyz::npz::NpzWriter::new(w);
        for (name, data) in arrays {
            let options =
                zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
            let mut writer = npz.array::<f32>(name, options)?.default_dtype().shape(&shape).begin_nd()?;
            writer.extend(data.iter().copied())?;
            writer.finish()?;
        }
        npz.zip_writer().finish().map_err(std::io::Error::other)?;
        Ok(())
    })?;
    Ok(())
}

pub fn convert(args: ConvertArgs) -> anyhow::Result<()> {
    let ckpt = Checkpoint::load(&args.input, args.variant)?;
    let stats = match (&args.stats, &ckpt.stats) {
        (Some(p), _) | (None, Some(p)) => {
            Some(motion::stats::Stats::load(p).with_context(|| format!("--stats {}", p.display()))?)
        }
        (None, None) => None,
    };
    let features = ckpt.config.network.features;
    if let Some(s) = stats.as_ref().filter(|s| s.dims() != features) {
        bail!("--stats: the statistics have {} dims, the network {features} features", s.dims());
    }
    let parameters: usize = ckpt.tensors.values().map(|t| t.data.len()).sum();
    ckpt.save_folder(&args.output)?;
    if let Some(s) = &stats {
        let path = args.output.join(model::checkpoint::STATS_FILE);
        s.write_safetensors(&path).with_context(|| format!("writing {}", path.display()))?;
    }
    // Building the network from the written folder proves that it loads.
    Checkpoint::load(&args.output, None)?.denoiser().context("the written folder does not load back")?;
    if args.json {
        let summary = serde_json::json!({
            "variant": ckpt.config.variant.to_string(), "tensors": ckpt.tensors.len(),
            "values": parameters, "stats": stats.is_some(), "output": args.output,
        });
        println!("{summary}");
    } else if stats.is_none() {
        tracing::warn!("no --stats given: {} has no stats.safetensors", args.output.display());
    }
    Ok(())
}
