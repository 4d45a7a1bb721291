//! `ohgesture train`: a prepared dataset (crate `data`) → a run folder (crate `train`) that is also a
//! checkpoint `generate` loads.

use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use train::DatasetRun;

/// The options of `ohgesture train` (its description is the `after_help` text).
#[derive(Args)]
#[command(after_help = "The run folder holds the newest checkpoint (model.safetensors, config.toml,
stats.safetensors: `generate --checkpoint RUN` loads it), train.toml, optimizer.safetensors,
log.jsonl, loss.png and the last checkpoints under checkpoints/. Ctrl-C saves a checkpoint and stops;
--resume continues exactly where the run stopped. The dataset decides the data dimensions of the
network (features, frames, seed frames, audio encoder and width, text width, emotions); --config sets
the rest (train.toml: lr, batch, steps, ... and [model.network]).

Examples:
  ohgesture train --data dataset/ -o run/ --config train.toml
  ohgesture train --data dataset/ -o run/ --resume
  ohgesture train --data dataset/ -o run/ --resume --device wgpu:0,wgpu:1
  ohgesture train --data dataset/ -o finetune/ --init model000450000.pt --steps 2000")]
pub struct TrainArgs {
    /// The dataset folder written by `ohgesture prepare`.
    #[arg(long)]
    data: PathBuf,
    /// The run's train.toml (default: the peers' hyper-parameters, batch 32).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The run folder.
    #[arg(short, long)]
    output: PathBuf,
    /// Continue the run in --output from its newest checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start from this checkpoint's weights (.pt, .safetensors or a checkpoint folder).
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Total optimiser steps (overrides the config's `steps`).
    #[arg(long)]
    steps: Option<u64>,
    /// Stop (saving a checkpoint) after this many minutes of training.
    #[arg(long)]
    minutes: Option<f64>,
    /// Where the steps run, one device or several (the batch split across them): cpu (the
    /// hand-written network, every core), flex (burn's CPU backend, the reference network), wgpu
    /// (the default adapter), wgpu:N (the N-th discrete GPU), e.g. `--device wgpu:0,wgpu:1`. burn
    /// devices need a build with `--features burn` (flex) or `--features wgpu`. A run moves between
    /// devices on --resume.
    #[arg(long, alias = "devices", default_value = "cpu")]
    device: Devices,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// `--device`: one device or a comma-separated list of them.
#[derive(Clone, Debug)]
pub struct Devices(pub Vec<model::DeviceSpec>);

impl std::str::FromStr for Devices {
    type Err = String;

    fn from_str(list: &str) -> Result<Self, String> {
        model::DeviceSpec::parse_list(list).map(Devices)
    }
}

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    let bar = crate::progress::bar(0, "training");
    let summary = train::train_on_dataset(&args.dataset_run(), &stop, &bar)
        .with_context(|| format!("training into {}", args.output.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary_json(&summary, &args.output))?);
    } else {
        eprintln!("trained to step {} → {}", summary.step, args.output.display());
    }
    Ok(())
}

impl TrainArgs {
    /// The library's view of these arguments.
    fn dataset_run(&self) -> DatasetRun<'_> {
        DatasetRun {
            data: &self.data,
            config: self.config.as_deref(),
            output: &self.output,
            resume: self.resume,
            init: self.init.as_deref(),
            steps: self.steps,
            minutes: self.minutes,
            devices: &self.device.0,
        }
    }
}

fn summary_json(s: &train::Summary, run: &Path) -> serde_json::Value {
    serde_json::json!({
        "run": run,
        "first_step": s.first_step,
        "step": s.step,
        "loss": s.loss,
        "valid_loss": s.valid_loss,
        "stopped": s.stopped,
        "variant": s.model.variant.to_string(),
    })
}
