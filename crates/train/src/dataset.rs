//! Training on a dataset folder that `data::prepare` wrote: its splits as [`WindowSource`]s, the
//! network's data dimensions taken from the dataset, and a run configured as `ohgesture train` is.

use crate::{run_dir, WindowSource};
use crate::{train, Error, Progress, Result, Summary, TrainConfig, TrainOptions, WindowDims, WindowRef};
use data::{Dataset, Split};
use model::{DeviceSpec, ModelConfig};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// A run on a dataset folder.
pub struct DatasetRun<'a> {
    /// The folder `data::prepare` wrote.
    pub data: &'a Path,
    /// The run's train.toml. Without one a resumed run keeps the settings it was started with (the
    /// run folder's train.toml), and a new run takes the peers' (`TrainConfig::default()`).
    pub config: Option<&'a Path>,
    /// The run folder.
    pub output: &'a Path,
    /// Continue the run in `output` from its newest checkpoint.
    pub resume: bool,
    /// Start from this checkpoint's weights (.pt, .safetensors or a checkpoint folder).
    pub init: Option<&'a Path>,
    /// Total optimiser steps, overriding the configuration's.
    pub steps: Option<u64>,
    /// Save and stop after this much training, minutes.
    pub minutes: Option<f64>,
    pub devices: &'a [DeviceSpec],
}

/// Trains as `run` says until done, `stop` is set or `run.minutes` have passed. `bar` shows the
/// steps, the loss and the speed.
pub fn train_on_dataset(
    run: &DatasetRun,
    stop: &AtomicBool,
    bar: &indicatif::ProgressBar,
) -> Result<Summary> {
    let dataset = Dataset::open(run.data)?;
    let mut config = match run.config {
        Some(path) => TrainConfig::read(path)?,
        None if run.resume && run.output.join(run_dir::TRAIN_FILE).is_file() => {
            TrainConfig::read(&run.output.join(run_dir::TRAIN_FILE))?
        }
        None => TrainConfig::default(),
    };
    if let Some(steps) = run.steps {
        config.steps = steps;
    }
    fit_to_dataset(&mut config.model, &dataset)?;
    let init = match run.init {
        Some(path) => Some(
            model::Checkpoint::load(path, None)
                .map_err(|source| Error::Init { path: path.into(), source })?,
        ),
        None => None,
    };
    let train_split = DatasetSplit { dataset: &dataset, split: Split::Train };
    if train_split.is_empty() {
        return Err(Error::Data(format!("{}: the dataset has no training windows", run.data.display())));
    }
    let valid_split = DatasetSplit { dataset: &dataset, split: Split::Valid };
    let valid = (!valid_split.is_empty()).then_some(&valid_split as &dyn WindowSource);
    let stats = dataset.dir().join(motion::stats::STATS_FILE);
    let deadline = run.minutes.map(|m| Instant::now() + Duration::from_secs_f64(m.max(0.0) * 60.0));
    let options =
        TrainOptions { resume: run.resume, init, stats: Some(&stats), stop, deadline, devices: run.devices };
    bar.set_length(config.steps);
    let started = Instant::now();
    let summary = train(&train_split, valid, &config, run.output, options, &mut |p: &Progress| {
        bar.set_position(p.step);
        bar.set_message(format!("loss {:.4} · {:.1} samples/s", p.loss, p.samples_per_s));
    })?;
    bar.finish_and_clear();
    tracing::info!("{} steps in {:.1} s", summary.step - summary.first_step, started.elapsed().as_secs_f64());
    Ok(summary)
}

/// Sets the network's data dimensions (features, frames, seed frames, audio encoder and width, text
/// width, emotions, frame rate) to the dataset's.
pub fn fit_to_dataset(model: &mut ModelConfig, dataset: &Dataset) -> Result<()> {
    let m = dataset.info();
    model.fps = m.fps;
    model.emotions = m.emotions.clone();
    model.network.features = m.features;
    model.network.frames = m.window;
    model.network.seed_frames = m.seed_frames;
    model.audio.encoder = m.audio.encoder.clone();
    model.audio.dim = m.audio.dim;
    let at = dataset.dir().display();
    match (m.text_dim, model.variant.has_text()) {
        (Some(dim), true) => model.text.dim = dim,
        (None, true) => {
            return Err(Error::Data(format!(
                "{at}: the {} variant reads word vectors, but the dataset was prepared without them \
                 (use `variant = \"dsg\"` in [model], or prepare the dataset with word vectors)",
                model.variant
            )))
        }
        (Some(_), false) => tracing::warn!("the dsg variant ignores the dataset's word vectors"),
        (None, false) => {}
    }
    model.validate().map_err(|e| Error::Data(format!("the network for {at}: {e}")))
}

/// One split of a dataset as the trainer's windows.
pub struct DatasetSplit<'a> {
    pub dataset: &'a Dataset,
    pub split: Split,
}

impl WindowSource for DatasetSplit<'_> {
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
