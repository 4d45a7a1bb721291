//! `ohgesture train`: a prepared dataset (crate `data`) → a run folder (crate `train`) that is also a
//! checkpoint `generate` loads.

use anyhow::{bail, Context};
use clap::Args;
use data::{Dataset, Split};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use train::{TrainConfig, TrainOptions, WindowDims, WindowRef, WindowSource};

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
    pub data: PathBuf,
    /// The run's train.toml (default: the peers' hyper-parameters, batch 32).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The run folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Continue the run in --output from its newest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Start from this checkpoint's weights (.pt, .safetensors or a checkpoint folder).
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Total optimiser steps (overrides the config's `steps`).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Stop (saving a checkpoint) after this many minutes of training.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Where the steps run, one device or several (the batch split across them): cpu (the
    /// hand-written network, every core), flex (burn's CPU backend, the reference network), wgpu
    /// (the default adapter), wgpu:N (the N-th discrete GPU), e.g. `--device wgpu:0,wgpu:1`. burn
    /// devices need a build with `--features burn` (flex) or `--features wgpu`. A run moves between
    /// devices on --resume.
    #[arg(long, alias = "devices", default_value = "cpu")]
    pub device: Devices,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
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
    let summary = train_dataset(&args, &stop, None)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary_json(&summary, &args.output))?);
    } else {
        eprintln!("trained to step {} → {}", summary.step, args.output.display());
    }
    Ok(())
}

/// Trains as `args` says until done, `stop` is set or `args.minutes` have passed. `on_step` sees every
/// logged step (the demo draws its own progress from it).
pub fn train_dataset(
    args: &TrainArgs,
    stop: &Arc<AtomicBool>,
    on_step: Option<&mut dyn FnMut(&train::Progress)>,
) -> anyhow::Result<train::Summary> {
    let dataset =
        Dataset::open(&args.data).with_context(|| format!("opening the dataset {}", args.data.display()))?;
    let run_config = args.output.join("train.toml");
    let mut config = match &args.config {
        Some(path) => TrainConfig::read(path)?,
        // A resumed run continues with the settings it was started with.
        None if args.resume && run_config.is_file() => TrainConfig::read(&run_config)?,
        None => TrainConfig::default(),
    };
    if let Some(steps) = args.steps {
        config.steps = steps;
    }
    fit_to_dataset(&mut config.model, &dataset)?;
    let init = match &args.init {
        Some(path) => {
            Some(model::Checkpoint::load(path, None).with_context(|| format!("--init {}", path.display()))?)
        }
        None => None,
    };
    let train_split = Source::new(&dataset, Split::Train);
    if train_split.is_empty() {
        bail!("{}: the dataset has no training windows", args.data.display());
    }
    let valid_split = Source::new(&dataset, Split::Valid);
    let valid = (!valid_split.is_empty()).then_some(&valid_split as &dyn WindowSource);
    let _timer = args.minutes.map(|m| StopTimer::start(stop.clone(), Duration::from_secs_f64(m * 60.0)));
    let stats = dataset.dir().join(motion::stats::STATS_FILE);
    let options =
        TrainOptions { resume: args.resume, init, stats: Some(&stats), stop, devices: &args.device.0 };
    let bar = crate::progress::bar(config.steps, "training");
    let started = Instant::now();
    let mut on_step = on_step;
    let mut progress = |p: &train::Progress| {
        bar.set_position(p.step);
        bar.set_message(format!("loss {:.4} · {:.1} samples/s", p.loss, p.samples_per_s));
        if let Some(f) = on_step.as_mut() {
            f(p);
        }
    };
    let summary = train::train(&train_split, valid, &config, &args.output, options, &mut progress)
        .with_context(|| format!("training into {}", args.output.display()))?;
    bar.finish_and_clear();
    tracing::info!("{} steps in {:.1} s", summary.step - summary.first_step, started.elapsed().as_secs_f64());
    Ok(summary)
}

/// The data dimensions of the network are the dataset's.
fn fit_to_dataset(model: &mut model::ModelConfig, dataset: &Dataset) -> anyhow::Result<()> {
    let m = dataset.info();
    model.fps = m.fps;
    model.emotions = m.emotions.clone();
    model.network.features = m.features;
    model.network.frames = m.window;
    model.network.seed_frames = m.seed_frames;
    model.audio.encoder = m.audio.encoder.clone();
    model.audio.dim = m.audio.dim;
    match (m.text_dim, model.variant.has_text()) {
        (Some(dim), true) => model.text.dim = dim,
        (None, true) => bail!(
            "{}: the {} variant reads word vectors, but the dataset was prepared without --vectors \
             (use `variant = \"dsg\"` in [model] or prepare with --vectors)",
            dataset.dir().display(),
            model.variant
        ),
        (Some(_), false) => tracing::warn!("the dsg variant ignores the dataset's word vectors"),
        (None, false) => {}
    }
    model.validate().map_err(|e| anyhow::anyhow!("the network for {}: {e}", dataset.dir().display()))
}

/// One split of a dataset as the trainer's windows.
struct Source<'a> {
    dataset: &'a Dataset,
    split: Split,
}

impl<'a> Source<'a> {
    fn new(dataset: &'a Dataset, split: Split) -> Self {
        Self { dataset, split }
    }
}

impl WindowSource for Source<'_> {
    fn dims(&self) -> WindowDims {
        let m = self.dataset.info();
        WindowDims {
            frames: m.window,
            features: m.features,
            audio_dim: m.audio.dim,
            text_dim: m.text_dim,
            emotions: m.emotions.len(),
        }
    }

    fn len(&self) -> usize {
        self.dataset.windows(self.split)
    }

    fn window(&self, i: usize) -> WindowRef<'_> {
        let w = self.dataset.window(self.split, i);
        WindowRef { motion: w.motion, audio: w.audio, text: w.text, emotion: w.emotion }
    }
}

/// Sets the stop flag after a wall-clock budget; dropping it ends the timer.
struct StopTimer {
    done: Arc<AtomicBool>,
}

impl StopTimer {
    fn start(stop: Arc<AtomicBool>, budget: Duration) -> Self {
        let done = Arc::new(AtomicBool::new(false));
        let finished = done.clone();
        let started = Instant::now();
        std::thread::spawn(move || {
            while !finished.load(Ordering::SeqCst) {
                if started.elapsed() >= budget {
                    stop.store(true, Ordering::SeqCst);
                    return;
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        });
        Self { done }
    }
}

impl Drop for StopTimer {
    fn drop(&mut self) {
        self.done.store(true, Ordering::SeqCst);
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
