//! The sizes of a demo run: its corpus, network, training and sampler.

use crate::{Layout, Options};
use generate::pipeline::Settings;
use std::sync::atomic::AtomicBool;

/// Optimiser steps: a fixed count, so that every machine that finishes them within `--minutes`
/// trains the same network (training is deterministic whatever the thread count). About 5.7 minutes
/// on a 2-core machine.
pub const TRAIN_STEPS: u64 = 2000;

/// Sizes of one demo run.
pub(crate) struct Plan {
    pub corpus: corpus::CorpusConfig,
    pub train: train::TrainConfig,
    pub minutes: Option<f64>,
    pub sampler_steps: usize,
    /// The FGD extractor and emotion classifier: the GENEA autoencoder (32-d latent, 30-frame
    /// windows), as the field measures, seeded by the demo's seed.
    pub extractor: eval::extractor::ExtractorConfig,
}

impl Plan {
    pub fn new(options: &Options) -> Self {
        let mut train = train::TrainConfig::default();
        // A small network of the real architecture (attention over time, text added to audio), and a
        // learning rate for minutes rather than the peers' weeks (3e-5).
        let net = &mut train.model.network;
        (net.latent, net.layers, net.heads, net.ff, net.local_heads) = (128, 2, 4, 256, 4);
        (net.style_latent, net.audio_latent) = (32, 32);
        // Seed dropout at one half (the peers: 0.1) teaches the network to take the posture from the
        // emotion when the seed is masked, as the first window is (`masked_first_seed`); the emotion is
        // dropped less often (0.2), so that more samples learn its style (the mean all-emotion accuracy
        // of seeds 0–2 rose from 0.756 to 0.795). A tenth of the windows train without their speech, so
        // that the network also takes speech guidance (`--speech-guidance`; the README's table).
        (train.lr, train.batch, train.seed, train.cond_mask_prob) = (5e-4, 32, options.seed, 0.5);
        (train.style_mask_prob, train.model.speech_mask_prob) = (Some(0.2), 0.1);
        (train.checkpoint_every, train.keep_last, train.valid_every, train.valid_windows) = (250, 2, 100, 64);
        train.steps = TRAIN_STEPS;
        // The full rate for four fifths of the steps, then a half cosine down to a tenth of it: a run
        // this short is still learning at its last step (a cosine over all of it lowered the rate too
        // soon and trained less), and settling at the end raised every seed's all-emotion accuracy (seeds
        // 0/1/2: 0.798/0.836/0.773 → 0.844/0.909/0.868) and lowered the raw FGD (325/286/338 →
        // 234/187/294), with the beat gap's mean over the seeds up from 0.096 to 0.116 (both at γ 1.5).
        (train.decay_from, train.decay_steps, train.lr_final) = (TRAIN_STEPS * 4 / 5, TRAIN_STEPS, 5e-5);
        // Independent voices: the emotion label is the only cue to the gesture style, so the model
        // must learn to follow it (with matching voices it could read the emotion off the prosody).
        let corpus =
            corpus::CorpusConfig { seed: options.seed, independent_voices: true, ..Default::default() };
        let mut extractor = eval::extractor::ExtractorConfig::default();
        extractor.training.seed = options.seed;
        let (minutes, sampler_steps) = (Some(options.minutes), Settings::default().steps);
        let mut plan = Plan { corpus, train, minutes, sampler_steps, extractor };
        if options.quick {
            plan.shrink();
        }
        plan
    }

    /// The reduced run of seconds: a tiny corpus and network, a few steps.
    fn shrink(&mut self) {
        (self.corpus.takes_per_emotion, self.corpus.take_seconds) = (2, 6.0);
        let net = &mut self.train.model.network;
        (net.latent, net.layers, net.heads, net.ff, net.local_heads) = (32, 1, 2, 64, 2);
        (net.style_latent, net.audio_latent) = (8, 8);
        (self.train.steps, self.train.batch, self.train.checkpoint_every) = (8, 4, 4);
        (self.train.valid_every, self.train.valid_windows) = (4, 4);
        (self.minutes, self.sampler_steps, self.extractor.training.epochs) = (None, 4, 2);
    }

    /// Trains a fresh run in `run/` on `dataset/`, its configuration written as `train.toml`.
    pub fn train(&self, out: &Layout, bar: &indicatif::ProgressBar) -> anyhow::Result<train::Summary> {
        let config = out.root.join("train.toml");
        fileio::write_atomic(&config, self.train.to_toml().as_bytes())?;
        let (data, output) = (out.dir("dataset"), out.dir("run"));
        if output.exists() {
            std::fs::remove_dir_all(&output).map_err(|e| anyhow::anyhow!("{}: {e}", output.display()))?;
        }
        let run = train::DatasetRun {
            data: &data,
            config: Some(&config),
            output: &output,
            resume: false,
            init: None,
            steps: None,
            minutes: self.minutes,
            devices: &[model::DeviceSpec::Cpu],
        };
        let summary = train::train_on_dataset(&run, &AtomicBool::new(false), bar)?;
        if let Some(minutes) = self.minutes.filter(|_| summary.step < self.train.steps) {
            // Another network than the demo's: its figures are not comparable with the README's.
            tracing::warn!(
                "training stopped by the clock at step {} of {} (--minutes {minutes}): a busy or slow \
                 machine; the figures below are of a network trained less than the demo's",
                summary.step,
                self.train.steps,
            );
        }
        Ok(summary)
    }
}
