//! The training loop: batches in a seeded order, the diffusion loss, backward, AdamW; validation, logs,
//! checkpoints, stop and exact resume (PEERS.md §B, §F).
//!
//! Everything random in step s comes from (seed, s) and the order of epoch e from (seed, e), so a run
//! resumed from the checkpoint at step s continues exactly as if it had never stopped.

use diffusion::Schedule;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::batcher::{Batcher, Dropout};
use crate::engine::{self, Engine};
use crate::log::{self, LogEntry};
use crate::run_dir::{self, Saved, LOG_FILE, PLOT_FILE};
use crate::window::WindowSource;
use crate::{epoch_order, plot, AdamW, Error, Result, StepRng, TrainConfig};
use model::checkpoint::STATS_FILE;
use model::{Checkpoint, DeviceSpec, ModelConfig, Weights};

/// How a run starts.
pub struct TrainOptions<'a> {
    /// Continue the run in `run_dir` from its newest checkpoint (its `[model]` must equal the config's).
    pub resume: bool,
    /// Start from these weights instead of `Weights::init`; the model configuration is taken from it.
    pub init: Option<Checkpoint>,
    /// Normalisation statistics to copy into the run as `stats.safetensors` (else the init checkpoint's,
    /// else those already in the run folder).
    pub stats: Option<&'a Path>,
    /// Set (e.g. by Ctrl-C) to save a checkpoint at the current step and return.
    pub stop: &'a AtomicBool,
    /// A wall-clock budget: past this instant the run saves a checkpoint and returns, as on `stop`.
    pub deadline: Option<Instant>,
    /// Where the steps run: `[DeviceSpec::Cpu]` (the hand-written tape), or burn devices, the batch
    /// split across them (cargo feature `burn`). A checkpoint written on one resumes on any other.
    pub devices: &'a [DeviceSpec],
}

/// Reported after every logged step.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub step: u64,
    pub steps: u64,
    pub loss: f64,
    pub samples_per_s: f64,
    pub valid_loss: Option<f64>,
}

/// The outcome of [`train`].
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The step the run started (or resumed) at, and the step it ended at (its last checkpoint).
    pub first_step: u64,
    pub step: u64,
    /// Training loss of the last step, validation loss of the last validation.
    pub loss: Option<f64>,
    pub valid_loss: Option<f64>,
    /// Whether the stop flag ended it before `steps`.
    pub stopped: bool,
    /// The model configuration that was trained (the init checkpoint's where one was given).
    pub model: ModelConfig,
}

/// Trains on `data` (validating on `valid`) into the run folder `run_dir`; see the crate docs and
/// [`crate::run_dir`] for the layout. `progress` is called on every logged step.
pub fn train(
    data: &dyn WindowSource,
    valid: Option<&dyn WindowSource>,
    config: &TrainConfig,
    run_dir: &Path,
    opts: TrainOptions<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Summary> {
    let mut config = config.clone();
    if let Some(init) = &opts.init {
        config.model = init.config.clone();
    }
    config.validate()?;
    check_dims(data, &config.model, "training")?;
    if let Some(v) = valid {
        check_dims(v, &config.model, "validation")?;
    }
    let per_epoch = (data.len() / config.batch) as u64;
    if per_epoch == 0 {
        let (windows, batch) = (data.len(), config.batch);
        return Err(Error::Data(format!("{windows} training windows is fewer than one batch of {batch}")));
    }
    std::fs::create_dir_all(run_dir).map_err(|e| Error::io(run_dir, e))?;
    let stats = stats_bytes(&opts, run_dir, &config.model)?;
    run_dir::remove_leftovers(run_dir)?;
    let (weights, optimizer, entries) = start(&config, run_dir, &opts)?;
    let first_step = optimizer.step;
    let engine = engine::open_with(opts.devices, weights, optimizer, config.objective())?;
    let mut run = Run {
        data,
        valid,
        schedule: Schedule::cosine(config.model.diffusion_steps),
        config: &config,
        run_dir,
        stats: stats.as_deref(),
        per_epoch,
        order: (u64::MAX, Vec::new()),
        batcher: Batcher::new(config.objective()),
        first_step,
        engine,
        entries,
        last: (None, None),
    };
    run.until_done(
        || opts.stop.load(Ordering::SeqCst) || opts.deadline.is_some_and(|d| Instant::now() >= d),
        progress,
    )
}

/// A run in progress: its data, state and reused buffers.
struct Run<'a> {
    data: &'a dyn WindowSource,
    valid: Option<&'a dyn WindowSource>,
    schedule: Schedule,
    config: &'a TrainConfig,
    run_dir: &'a Path,
    stats: Option<&'a [u8]>,
    per_epoch: u64,
    /// The epoch whose window order `order.1` is.
    order: (u64, Vec<usize>),
    batcher: Batcher,
    first_step: u64,
    engine: Box<dyn Engine>,
    entries: Vec<LogEntry>,
    /// The last training and validation losses.
    last: (Option<f64>, Option<f64>),
}

impl Run<'_> {
    /// Steps until `config.steps` or until `stop()` says so, logging, validating and saving on schedule.
    fn until_done(
        &mut self,
        stop: impl Fn() -> bool,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<Summary> {
        let c = self.config;
        // A fresh run saves step 0; a resumed one rewrites the root, log and plot from its checkpoint,
        // which a killed process may have left a step ahead or mixed from two checkpoints.
        self.save()?;
        let mut timer = (Instant::now(), 0usize);
        while self.engine.steps() < c.steps {
            if stop() {
                self.save()?;
                return Ok(self.summary(true));
            }
            let loss = self.step()?;
            timer.1 += c.batch;
            let done = self.engine.steps();
            let valid_loss = if self.valid.is_some() && done.is_multiple_of(c.valid_every) {
                Some(self.validation()?)
            } else {
                None
            };
            self.last = (Some(loss), valid_loss.or(self.last.1));
            if done.is_multiple_of(c.log_every) || done == c.steps || valid_loss.is_some() {
                let samples_per_s = timer.1 as f64 / timer.0.elapsed().as_secs_f64();
                timer = (Instant::now(), 0);
                let lr = c.lr_at(done - 1);
                self.log(LogEntry { step: done, loss, lr, samples_per_s, valid_loss }, progress)?;
            }
            if done.is_multiple_of(c.checkpoint_every) || done == c.steps {
                self.save()?;
            }
        }
        Ok(self.summary(false))
    }

    fn summary(&self, stopped: bool) -> Summary {
        let (loss, valid_loss) = self.last;
        let (first_step, step, model) = (self.first_step, self.engine.steps(), self.config.model.clone());
        Summary { first_step, step, loss, valid_loss, stopped, model }
    }

    /// Appends a log line (rewriting `log.jsonl`) and reports it.
    fn log(&mut self, entry: LogEntry, progress: &mut dyn FnMut(&Progress)) -> Result<()> {
        let LogEntry { step, loss, samples_per_s, valid_loss, .. } = entry;
        tracing::info!(step, loss, samples_per_s, valid_loss, "training");
        progress(&Progress { step, steps: self.config.steps, loss, samples_per_s, valid_loss });
        self.entries.push(entry);
        log::write(&self.run_dir.join(LOG_FILE), &self.entries)
    }

    /// Writes the checkpoint of the current step, the log and the loss curve.
    fn save(&self) -> Result<()> {
        let ((weights, optimizer), config, stats) = (self.engine.state(), self.config, self.stats);
        let saved = Saved { step: optimizer.step, weights: &weights, optimizer: &optimizer, config, stats };
        run_dir::save(self.run_dir, &saved)?;
        log::write(&self.run_dir.join(LOG_FILE), &self.entries)?;
        plot::write(&self.run_dir.join(PLOT_FILE), &self.entries)
    }

    /// One optimiser step on the next batch of the epoch's order; returns its loss (before the update).
    fn step(&mut self) -> Result<f64> {
        let c = self.config;
        let step = self.engine.steps();
        let epoch = step / self.per_epoch;
        if self.order.0 != epoch {
            self.order = (epoch, epoch_order(c.seed, epoch, self.data.len()));
        }
        let first = ((step % self.per_epoch) as usize) * c.batch;
        let indices = &self.order.1[first..first + c.batch];
        let mut rng = StepRng::train(c.seed, step);
        self.batcher.fill(self.data, indices, &c.model, &self.schedule, c.dropout(), &mut rng)?;
        let batch = self.batcher.view(&c.model);
        self.engine.step(&batch, &self.batcher.x0, &c.adamw_at(step))
    }

    /// Mean loss over the first `valid_windows` validation windows, with the fixed t and ε of
    /// [`StepRng::valid`] and no condition dropout.
    fn validation(&mut self) -> Result<f64> {
        let (Some(valid), c) = (self.valid, self.config) else { return Ok(f64::NAN) };
        let count = valid.len().min(c.valid_windows);
        let (mut total, mut first) = (0.0, 0);
        while first < count {
            let indices: Vec<usize> = (first..count.min(first + c.batch)).collect();
            let mut rng = StepRng::valid(c.seed, (first / c.batch) as u64);
            self.batcher.fill(valid, &indices, &c.model, &self.schedule, Dropout::NONE, &mut rng)?;
            let batch = self.batcher.view(&c.model);
            total += self.engine.loss(&batch, &self.batcher.x0)? * indices.len() as f64;
            first += indices.len();
        }
        Ok(total / count.max(1) as f64)
    }
}

/// Fresh weights (or the init checkpoint's) at step 0, or the newest checkpoint of the run when resuming.
fn start(
    config: &TrainConfig,
    run_dir: &Path,
    opts: &TrainOptions<'_>,
) -> Result<(Weights, AdamW, Vec<LogEntry>)> {
    let existing = run_dir::checkpoints(run_dir)?;
    if !opts.resume {
        if !existing.is_empty() {
            return Err(Error::run(
                run_dir,
                "already holds a training run; resume it or choose an empty folder",
            ));
        }
        let weights = match &opts.init {
            Some(init) => Weights::from_tensors(
                init.tensors.clone(),
                init.config.clone(),
                &init.source.display().to_string(),
            )?,
            None => Weights::init(config.model.clone(), config.seed),
        };
        let optimizer = AdamW::new(&weights);
        return Ok((weights, optimizer, Vec::new()));
    }
    let Some((step, dir)) = existing.last() else {
        return Err(Error::run(run_dir, "has no checkpoint to resume from"));
    };
    let saved = TrainConfig::read(&dir.join(run_dir::TRAIN_FILE))?;
    let changed = config.trajectory_changes(&saved);
    if !changed.is_empty() {
        let message =
            format!("resuming needs the run's own {}; the configuration given differs", changed.join(", "));
        return Err(Error::run(&dir.join(run_dir::TRAIN_FILE), message));
    }
    let (weights, optimizer) = run_dir::load(dir, &config.model, *step)?;
    let mut entries = log::read(&run_dir.join(LOG_FILE))?;
    entries.retain(|e| e.step <= *step);
    tracing::info!(step, "resuming from {}", dir.display());
    Ok((weights, optimizer, entries))
}

/// The bytes of the statistics to store with every checkpoint, checked against the feature count.
fn stats_bytes(opts: &TrainOptions<'_>, run_dir: &Path, model: &ModelConfig) -> Result<Option<Vec<u8>>> {
    let existing = run_dir.join(STATS_FILE);
    let chosen = opts
        .stats
        .map(Path::to_path_buf)
        .or_else(|| opts.init.as_ref().and_then(|c| c.stats.clone()))
        .or_else(|| existing.is_file().then_some(existing));
    let Some(path) = chosen else { return Ok(None) };
    let stats =
        motion::stats::Stats::read_safetensors(&path).map_err(|e| Error::run(&path, e.to_string()))?;
    if stats.dims() != model.network.features {
        return Err(Error::run(
            &path,
            format!("statistics of {} features, the model has {}", stats.dims(), model.network.features),
        ));
    }
    Ok(Some(std::fs::read(&path).map_err(|e| Error::io(&path, e))?))
}

/// Checks that a source's windows fit the network; the error names both numbers.
fn check_dims(source: &dyn WindowSource, model: &ModelConfig, name: &'static str) -> Result<()> {
    let d = source.dims();
    let n = &model.network;
    let mut pairs = vec![
        ("frames", d.frames, "network.frames", n.frames),
        ("features", d.features, "network.features", n.features),
        ("audio_dim", d.audio_dim, "audio.dim", model.audio.dim),
        ("emotions", d.emotions, "emotions count", model.styles()),
    ];
    if model.variant.has_text() {
        pairs.push(("text_dim", d.text_dim.unwrap_or(0), "text.dim", model.text.dim));
    }
    for (what, dataset, model_field, model) in pairs {
        if dataset != model {
            return Err(Error::Dims { source_name: name, what, dataset, model_field, model });
        }
    }
    Ok(())
}
