//! Builds a training batch from windows: the noisy motion x_t, timesteps, seeds, one-hot emotions and
//! dropout masks, drawn from one [`StepRng`], into buffers reused from step to step.

use diffusion::Schedule;
use rayon::prelude::*;

use crate::loss::forward_process;
use crate::window::WindowRef;
use crate::window::WindowSource;
use crate::{Batch, Error, Objective, Result, StepRng};
use model::ModelConfig;

/// Per-sample probabilities of dropping each condition, independently.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Dropout {
    /// The emotion embedding (zeroed at its output).
    pub style: f64,
    /// The seed (zeroed at its Linear's input).
    pub seed: f64,
    /// The speech: audio features and word vectors zeroed at the input.
    pub speech: f64,
}

impl Dropout {
    /// No dropout: validation batches.
    pub const NONE: Self = Self { style: 0.0, seed: 0.0, speech: 0.0 };
}

/// The owned inputs and target of one batch.
#[derive(Default)]
pub struct Batcher {
    /// What the batch is for: a guided objective doubles it.
    objective: Objective,
    /// Samples in the batch (windows × the objective's copies).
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
    pub fn new(objective: Objective) -> Self {
        Self { objective, ..Self::default() }
    }

    /// Fills the batch with windows `indices` of `source`. Per sample, in order: t ~ U{0..T−1}, then the
    /// emotion and seed dropouts, then the speech dropout (audio and text zeroed) where `drop.speech`
    /// is above 0; then ε, one forked stream per sample. A window whose slices or label do not fit
    /// `model` is an error naming it. With a guided objective each window is followed in the batch by
    /// its unconditional copy: the same x_t, t and inputs, emotion and seed dropped, and the speech
    /// where the network learns the null speech (`model.speech_mask_prob` > 0); `x0` keeps one entry
    /// per window.
    pub fn fill(
        &mut self,
        source: &dyn WindowSource,
        indices: &[usize],
        model: &ModelConfig,
        schedule: &Schedule,
        drop: Dropout,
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
            self.keep_style.push(rng.uniform.unit_f64() >= drop.style);
            self.keep_seed.push(rng.uniform.unit_f64() >= drop.seed);
            // Drawn only where speech is dropped, so that the peers' batches keep their stream.
            if drop.speech > 0.0 && rng.uniform.unit_f64() < drop.speech {
                self.mask_speech(s);
            }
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
        if self.objective.copies() == 2 {
            self.add_unconditional_copies(model.speech_mask_prob > 0.0);
        }
        Ok(())
    }

    /// Zeroes sample `s`'s audio and text: the null speech.
    fn mask_speech(&mut self, s: usize) {
        for v in [&mut self.audio, &mut self.text] {
            let per = v.len() / self.size;
            v[s * per..(s + 1) * per].fill(0.0);
        }
    }

    /// Each sample followed by its copy with the emotion and the seed dropped (c∅), and the speech
    /// where `null_speech`.
    fn add_unconditional_copies(&mut self, null_speech: bool) {
        let b = self.size;
        let twice = |v: &mut Vec<f32>| {
            let per = v.len() / b;
            *v = v.chunks_exact(per.max(1)).flat_map(|s| s.iter().chain(s)).copied().collect();
        };
        for v in [&mut self.x_t, &mut self.seed, &mut self.style, &mut self.audio, &mut self.text] {
            if !v.is_empty() {
                twice(v);
            }
        }
        self.t = self.t.iter().flat_map(|&t| [t, t]).collect();
        for keep in [&mut self.keep_style, &mut self.keep_seed] {
            *keep = keep.iter().flat_map(|&k| [k, false]).collect();
        }
        self.size = 2 * b;
        if null_speech {
            (0..b).for_each(|s| self.mask_speech(2 * s + 1));
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{InMemoryWindows, WindowDims};

    /// A tiny text-conditioned model and `count` windows whose values are all non-zero.
    fn tiny_windows(count: usize) -> (ModelConfig, InMemoryWindows) {
        let mut model = ModelConfig::published(model::Variant::Ohgesture);
        let n = &mut model.network;
        (n.frames, n.features, n.seed_frames) = (6, 3, 2);
        (model.audio.dim, model.text.dim) = (2, 4);
        let dims =
            WindowDims { frames: 6, features: 3, audio_dim: 2, text_dim: Some(4), emotions: model.styles() };
        let mut windows = InMemoryWindows::new(dims);
        for k in 0..count {
            let value = |len: usize| (0..len).map(|i| (1 + i + 10 * k) as f32).collect::<Vec<f32>>();
            windows.push(&value(18), &value(12), Some(&value(24)), k % 6).unwrap();
        }
        (model, windows)
    }

    #[test]
    fn speech_dropout_zeroes_a_windows_audio_and_text_together() {
        let (mut model, windows) = tiny_windows(16);
        let schedule = Schedule::cosine(1000);
        let indices: Vec<usize> = (0..16).collect();
        let mut batcher = Batcher::new(Objective::PLAIN);
        let drop = Dropout { speech: 0.5, ..Dropout::NONE };
        batcher.fill(&windows, &indices, &model, &schedule, drop, &mut StepRng::train(4, 9)).unwrap();
        let batch = batcher.view(&model);
        let mut masked = 0;
        for s in 0..16 {
            let (one, window) = (batch.samples(s..s + 1), windows.window(s));
            if one.audio.iter().all(|&v| v == 0.0) {
                assert!(one.text.unwrap().iter().all(|&v| v == 0.0), "sample {s}: text masked with audio");
                masked += 1;
            } else {
                assert_eq!((one.audio, one.text), (window.audio, window.text), "sample {s} as drawn");
            }
            assert_eq!(one.style[window.emotion], 1.0, "the emotion stays");
        }
        assert!((3..=13).contains(&masked), "{masked} of 16 masked at p = 0.5");
        // A guided batch's unconditional copies lose the speech where the network learns the null
        // speech, dropout or not.
        model.speech_mask_prob = 0.1;
        let mut guided = Batcher::new(Objective { guidance: 2.0 });
        guided
            .fill(&windows, &indices[..3], &model, &schedule, Dropout::NONE, &mut StepRng::train(4, 9))
            .unwrap();
        let g = guided.view(&model);
        for s in 0..3 {
            assert_eq!(g.samples(2 * s..2 * s + 1).audio, windows.window(s).audio);
            let copy = g.samples(2 * s + 1..2 * s + 2);
            assert!(copy.audio.iter().chain(copy.text.unwrap()).all(|&v| v == 0.0), "c∅ of {s}");
        }
    }

    #[test]
    fn a_guided_batch_follows_each_window_with_its_unconditional_copy() {
        let (model, windows) = tiny_windows(3);
        let schedule = Schedule::cosine(1000);
        let fill = |objective: Objective| {
            let mut batcher = Batcher::new(objective);
            batcher
                .fill(&windows, &[2, 0, 1], &model, &schedule, Dropout::NONE, &mut StepRng::train(4, 9))
                .unwrap();
            batcher
        };
        let (plain, guided) = (fill(Objective::PLAIN), fill(Objective { guidance: 2.0 }));
        assert_eq!((plain.size, guided.size), (3, 6));
        assert_eq!(plain.x0, guided.x0, "one target per window");
        let (p, g) = (plain.view(&model), guided.view(&model));
        for s in 0..3 {
            for k in [2 * s, 2 * s + 1] {
                let (one, two) = (p.samples(s..s + 1), g.samples(k..k + 1));
                assert_eq!((one.x_t, one.t, one.seed, one.audio), (two.x_t, two.t, two.seed, two.audio));
                assert_eq!((one.style, one.text), (two.style, two.text));
            }
            assert_eq!((g.keep_style[2 * s], g.keep_seed[2 * s]), (true, true), "the window as drawn");
            assert_eq!((g.keep_style[2 * s + 1], g.keep_seed[2 * s + 1]), (false, false), "c∅");
        }
    }
}
