//! Builds a training batch from windows: the noisy motion x_t, timesteps, seeds, one-hot emotions and
//! dropout masks, drawn from one [`StepRng`], into buffers reused from step to step.

use diffusion::Schedule;
use rayon::prelude::*;

use crate::loss::forward_process;
use crate::window::WindowRef;
use crate::window::WindowSource;
use crate::{Batch, Error, Result, StepRng};
use model::ModelConfig;

/// The owned inputs and target of one batch.
#[derive(Default)]
pub struct Batcher {
    pub size: usize,
    /// Clean motion x0, `(B, F, features)`: the target.
    pub x0: Vec<f32>,
    eps: Vec<f32>,
    x_t: Vec<f32>,
    t: Vec<usize>,
    seed: Vec<f32>,
    style: Vec<f32>,
    audio: Vec<f32>,
    text: Vec<f32>,
    keep_style: Vec<bool>,
    keep_seed: Vec<bool>,
}

impl Batcher {
    /// Fills the batch with windows `indices` of `source`. Per sample, in order: t ~ U{0..T−1}, then the
    /// emotion and seed dropouts (each with probability `drop`); then ε, one forked stream per sample. A window whose
    /// slices or label do not fit `model` is an error naming it.
    pub fn fill(
        &mut self,
        source: &dyn WindowSource,
        indices: &[usize],
        model: &ModelConfig,
        schedule: &Schedule,
        drop: f64,
        rng: &mut StepRng,
    ) -> Result<()> {
        let n = &model.network;
        let (b, f, feat) = (indices.len(), n.frames, n.features);
        let styles = model.styles();
        let text_dim = model.variant.has_text().then_some(model.text.dim);
        self.size = b;
        let resize = |v: &mut Vec<f32>, len: usize| {
            v.clear();
            v.resize(len, 0.0);
        };
        resize(&mut self.x0, b * f * feat);
        resize(&mut self.seed, b * feat * n.seed_frames);
        resize(&mut self.style, b * styles);
        resize(&mut self.audio, b * f * model.audio.dim);
        resize(&mut self.text, b * f * text_dim.unwrap_or(0));
        self.t.clear();
        self.keep_style.clear();
        self.keep_seed.clear();
        for (s, &i) in indices.iter().enumerate() {
            let w = source.window(i);
            check_window(&w, i, model)?;
            self.x0[s * f * feat..(s + 1) * f * feat].copy_from_slice(w.motion);
            let seed = &mut self.seed[s * feat * n.seed_frames..(s + 1) * feat * n.seed_frames];
            for frame in 0..n.seed_frames {
                for (c, &v) in w.motion[frame * feat..(frame + 1) * feat].iter().enumerate() {
                    seed[c * n.seed_frames + frame] = v;
                }
            }
            self.style[s * styles + w.emotion] = 1.0;
            let audio_width = f * model.audio.dim;
            self.audio[s * audio_width..(s + 1) * audio_width].copy_from_slice(w.audio);
            if let (Some(dim), Some(text)) = (text_dim, w.text) {
                self.text[s * f * dim..(s + 1) * f * dim].copy_from_slice(text);
            }
            self.t.push(rng.uniform.below(schedule.len()));
            self.keep_style.push(rng.uniform.unit_f64() >= drop);
            self.keep_seed.push(rng.uniform.unit_f64() >= drop);
        }
        resize(&mut self.eps, self.x0.len());
        resize(&mut self.x_t, self.x0.len());
        // One noise stream per sample, forked in order, so the batch is the same on any thread count.
        let streams: Vec<_> = (0..b).map(|_| rng.noise.fork()).collect();
        let per = f * feat;
        let (x0, t) = (&self.x0, &self.t);
        (self.eps.par_chunks_mut(per), self.x_t.par_chunks_mut(per), streams)
            .into_par_iter()
            .enumerate()
            .for_each(|(s, (eps, x_t, mut noise))| {
                forward_process(schedule, t[s], &x0[s * per..(s + 1) * per], &mut noise, eps, x_t)
            });
        Ok(())
    }

    pub fn view(&self, model: &ModelConfig) -> Batch<'_> {
        Batch {
            batch: self.size,
            x_t: &self.x_t,
            t: &self.t,
            seed: &self.seed,
            style: &self.style,
            audio: &self.audio,
            text: model.variant.has_text().then_some(&self.text[..]),
            keep_style: &self.keep_style,
            keep_seed: &self.keep_seed,
        }
    }
}

/// Checks one window's slice lengths and label against the network.
fn check_window(w: &WindowRef<'_>, index: usize, model: &ModelConfig) -> Result<()> {
    let n = &model.network;
    let text = model.variant.has_text().then_some(w.text).flatten().map(|t| (t.len(), model.text.dim));
    let fields = [
        ("motion", Some((w.motion.len(), n.features))),
        ("audio", Some((w.audio.len(), model.audio.dim))),
        ("text", text),
    ];
    for (name, sizes) in fields {
        if let Some((got, width)) = sizes.filter(|(got, width)| *got != n.frames * width) {
            return Err(Error::Data(format!(
                "window {index}: {name} has {got} values, expected {} frames × {width}",
                n.frames
            )));
        }
    }
    if w.emotion >= model.styles() {
        return Err(Error::Data(format!(
            "window {index}: emotion {} is not below the model's {} emotions",
            w.emotion,
            model.styles()
        )));
    }
    Ok(())
}
