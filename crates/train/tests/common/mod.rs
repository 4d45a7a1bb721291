//! Shared by the integration tests: a tiny configuration and deterministic batches.
#![allow(dead_code)]

use model::{ModelConfig, Variant};
use train::{random_stream, Batch, InMemoryWindows, SplitMix64, TrainConfig, WindowDims};

/// The gradient-check configuration of the brief: latent 16, 2 layers, 2 heads, local_heads 2, ff 32,
/// 12 features, 22 frames, window 11, 4 seed frames, small audio and text widths.
pub fn tiny(variant: Variant) -> ModelConfig {
    let mut c = ModelConfig::published(variant);
    let n = &mut c.network;
    (n.features, n.latent, n.layers, n.heads, n.ff, n.seed_frames) = (12, 16, 2, 2, 32, 4);
    (n.frames, n.local_window, n.local_heads, n.style_latent, n.audio_latent) = (22, 11, 2, 4, 8);
    n.timestep_table = 1000;
    (c.audio.dim, c.text.dim) = (10, 6);
    c
}

/// Owned inputs of a [`Batch`].
pub struct Owned {
    pub batch: usize,
    pub x_t: Vec<f32>,
    pub t: Vec<usize>,
    pub seed: Vec<f32>,
    pub style: Vec<f32>,
    pub audio: Vec<f32>,
    pub text: Option<Vec<f32>>,
    pub keep_style: Vec<bool>,
    pub keep_seed: Vec<bool>,
}

fn normal(rng: &mut SplitMix64, n: usize) -> Vec<f32> {
    (0..n).map(|_| ((rng.unit_f64() + rng.unit_f64() + rng.unit_f64() - 1.5) * 2.0) as f32).collect()
}

impl Owned {
    /// A random batch for `config`; `keep` gives the dropout flags (style, seed) of each sample.
    pub fn random(config: &ModelConfig, keep: &[(bool, bool)], seed: u64) -> Self {
        let n = &config.network;
        let b = keep.len();
        let mut rng = random_stream(seed, 99, 0);
        let f = n.frames;
        let styles = config.styles();
        let mut style = vec![0.0; b * styles];
        for s in 0..b {
            style[s * styles + (s * 4 + 1) % styles] = 1.0;
        }
        Owned {
            batch: b,
            x_t: normal(&mut rng, b * f * n.features),
            t: (0..b).map(|s| [17, 640, 3, 999][s % 4]).collect(),
            seed: normal(&mut rng, b * n.features * n.seed_frames),
            style,
            audio: normal(&mut rng, b * f * config.audio.dim),
            text: config.variant.has_text().then(|| normal(&mut rng, b * f * config.text.dim)),
            keep_style: keep.iter().map(|k| k.0).collect(),
            keep_seed: keep.iter().map(|k| k.1).collect(),
        }
    }

    pub fn view(&self) -> Batch<'_> {
        Batch {
            batch: self.batch,
            x_t: &self.x_t,
            t: &self.t,
            seed: &self.seed,
            style: &self.style,
            audio: &self.audio,
            text: self.text.as_deref(),
            keep_style: &self.keep_style,
            keep_seed: &self.keep_seed,
        }
    }
}

/// `(B, F, D)` frame-major → `(B, D, 1, F)` feature-major, and back with `inverse`.
pub fn to_feature_major(x: &[f32], b: usize, f: usize, d: usize) -> Vec<f32> {
    let mut out = vec![0.0; x.len()];
    for s in 0..b {
        for fr in 0..f {
            for c in 0..d {
                out[(s * d + c) * f + fr] = x[(s * f + fr) * d + c];
            }
        }
    }
    out
}

/// `count` windows of smooth, distinct motion with matching audio and text, emotions cycling.
pub fn windows(model: &ModelConfig, count: usize) -> InMemoryWindows {
    let n = &model.network;
    let text_dim = model.variant.has_text().then_some(model.text.dim);
    let dims = WindowDims {
        frames: n.frames,
        features: n.features,
        audio_dim: model.audio.dim,
        text_dim,
        emotions: model.styles(),
    };
    let mut w = InMemoryWindows::new(dims);
    for k in 0..count {
        let phase = k as f32 * 1.7;
        let motion: Vec<f32> = (0..n.frames * n.features)
            .map(|i| {
                let (f, c) = ((i / n.features) as f32, (i % n.features) as f32);
                (0.15 * f * (1.0 + 0.1 * c) + phase + c).sin()
            })
            .collect();
        let audio: Vec<f32> =
            (0..n.frames * model.audio.dim).map(|i| ((i as f32) * 0.37 + phase).cos()).collect();
        let text: Option<Vec<f32>> =
            text_dim.map(|d| (0..n.frames * d).map(|i| ((i as f32) * 0.11 - phase).sin()).collect());
        w.push(&motion, &audio, text.as_deref(), k % model.styles()).unwrap();
    }
    w
}

pub fn config(variant: Variant, steps: u64) -> TrainConfig {
    TrainConfig {
        lr: 2e-3,
        batch: 4,
        steps,
        seed: 3,
        checkpoint_every: 4,
        keep_last: 2,
        valid_every: 3,
        valid_windows: 3,
        log_every: 1,
        model: tiny(variant),
        ..TrainConfig::default()
    }
}
