use crate::{Options, Unconditional};
use model::View;

/// The network on one window's conditions: x̂0 from x_t, every pass of the guidance in one batch.
///
/// With c the conditions, c∅ = c without the emotion and the seed (the paper's null) and c∅∅ = c∅
/// without the speech (audio and words zeroed), guidance γ and speech guidance γₛ give
/// x̂0 = G(c∅∅) + γₛ·(G(c∅) − G(c∅∅)) + γ·(G(c) − G(c∅)), written as weights on the passes:
///
/// | γₛ | passes | weights |
/// |---|---|---|
/// | 1 (the paper) | c, c∅ | γ, 1 − γ (`diffusion::guide`; c alone when γ = 1) |
/// | γ | c, c∅∅ | γ, 1 − γ |
/// | other | c, c∅, c∅∅ | γ, γₛ − γ, 1 − γₛ |
///
/// Emotion interpolation puts c with the other emotion in place of c∅ (γₛ = 1 only).
pub struct Guided<'a> {
    net: &'a dyn model::Predictor,
    workspace: model::Workspace,
    batch: usize,
    /// Each pass's weight in x̂0.
    weights: Vec<f32>,
    /// Per pass: emotion and seed masked (c∅), and speech zeroed (c∅∅).
    uncond: Vec<bool>,
    silent: Vec<bool>,
    frames: usize,
    /// Per sample: x_t `(features, 1, frames)`, seed `(features, 1, seed)`, audio/text `(frames, dim)`.
    x: Vec<f32>,
    t: Vec<i64>,
    seed: Vec<f32>,
    style: Vec<f32>,
    audio: Vec<f32>,
    text: Option<Vec<f32>>,
    out: Vec<f32>,
}

impl<'a> Guided<'a> {
    pub fn new(net: &'a dyn model::Predictor, opts: &Options, frames: usize) -> Result<Self, crate::Error> {
        let (gamma, speech) = (opts.guidance, opts.speech_guidance);
        // (emotion weights, c∅, speech zeroed, weight) of each pass after the conditional one.
        let null = |silent: bool, weight: f32| (opts.emotion.clone(), true, silent, weight);
        let others = match &opts.unconditional {
            _ if gamma == 1.0 && speech == 1.0 => vec![],
            Unconditional::Emotion(e2) => vec![(e2.clone(), false, false, 1.0 - gamma)],
            Unconditional::Null if speech == 1.0 => vec![null(false, 1.0 - gamma)],
            Unconditional::Null if speech == gamma => vec![null(true, 1.0 - gamma)],
            Unconditional::Null => vec![null(false, speech - gamma), null(true, 1.0 - speech)],
        };
        let (mut style, mut uncond, mut silent, mut weights) =
            (opts.emotion.clone(), vec![false], vec![false], vec![gamma]);
        for (emotion, masked, quiet, weight) in others {
            style.extend_from_slice(&emotion);
            uncond.push(masked);
            silent.push(quiet);
            weights.push(weight);
        }
        let (batch, features) = (weights.len(), net.config().network.features);
        Ok(Self {
            net,
            workspace: model::Workspace::default(),
            batch,
            weights,
            uncond,
            silent,
            frames,
            x: vec![0.0; batch * features * frames],
            t: vec![0; batch],
            seed: vec![],
            style,
            audio: vec![],
            text: None,
            out: vec![0.0; batch * features * frames],
        })
    }

    /// Sets the window's conditions: audio `(frames, dim)`, text `(frames, dim)` and the seed, normalised
    /// `(seed_frames, features)` row-major.
    pub fn set_window(&mut self, audio: &[f32], text: &Option<Vec<f32>>, seed_frames_major: &[f32]) {
        let features = self.net.config().network.features;
        let seed_frames = seed_frames_major.len() / features;
        let mut seed = vec![0f32; seed_frames_major.len()];
        for f in 0..seed_frames {
            for d in 0..features {
                seed[d * seed_frames + f] = seed_frames_major[f * features + d];
            }
        }
        self.seed = seed.repeat(self.batch);
        self.audio = audio.repeat(self.batch);
        self.text = text.as_ref().map(|t| t.repeat(self.batch));
        for (s, _) in self.silent.iter().enumerate().filter(|(_, &quiet)| quiet) {
            self.audio[s * audio.len()..(s + 1) * audio.len()].fill(0.0);
            if let (Some(all), Some(one)) = (self.text.as_mut(), text) {
                all[s * one.len()..(s + 1) * one.len()].fill(0.0);
            }
        }
    }
}

impl Guided<'_> {
    /// Writes x̂0 for `x_t` `(features, 1, frames)` at model step `t_model` into `x0`.
    pub fn predict_x0(&mut self, x_t: &[f32], t_model: usize, x0: &mut [f32]) -> Result<(), model::Error> {
        let n = x_t.len();
        for b in 0..self.batch {
            self.x[b * n..(b + 1) * n].copy_from_slice(x_t);
        }
        self.t.fill(t_model as i64);
        let c = self.net.config();
        let (b, f, features) = (self.batch, self.frames, c.network.features);
        let inputs = model::Inputs {
            x: View::new("x", &self.x, [b, features, 1, f])?,
            t: View::new("t", &self.t, [b])?,
            seed: View::new("seed", &self.seed, [b, features, 1, c.network.seed_frames])?,
            style: View::new("style", &self.style, [b, c.styles()])?,
            audio: View::new("audio", &self.audio, [b, f, c.audio.dim])?,
            text: self.text.as_deref().map(|t| View::new("text", t, [b, f, c.text.dim])).transpose()?,
            mask_local: None,
        };
        self.net.predict(&inputs, &self.uncond, &mut self.workspace, &mut self.out)?;
        x0.copy_from_slice(&self.out[..n]);
        if let [gamma, _] = self.weights[..] {
            diffusion::guide(x0, &self.out[n..], gamma);
        } else if let [w_c, w_null, w_silent] = self.weights[..] {
            let (null, silent) = self.out[n..].split_at(n);
            for ((x, u), z) in x0.iter_mut().zip(null).zip(silent) {
                *x = w_c * *x + w_null * u + w_silent * z;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake::Recorder;
    use crate::Sampler;

    /// One pass's (audio, text).
    type Heard = (Vec<f32>, Vec<f32>);

    /// What each pass heard, and the x̂0 of a network whose every pass predicts its
    /// own index + 1 (c → 1, the next → 2, …).
    fn passes(speech_guidance: f32, unconditional: Unconditional) -> (Vec<Heard>, f32) {
        let mut config = model::ModelConfig { speech_mask_prob: 0.1, ..Default::default() };
        let n = &mut config.network;
        (n.features, n.seed_frames) = (2, 1);
        (config.audio.dim, config.text.dim) = (3, 2);
        // Records the audio and text of each call; predicts each pass's index + 1.
        let hear = |inp: &model::Inputs<'_>| -> Heard {
            (inp.audio.data().to_vec(), inp.text.map_or(vec![], |t| t.data().to_vec()))
        };
        let ears = Recorder::new(config, hear, |inp, out| {
            for (b, pass) in out.chunks_mut(out.len() / inp.t.dims()[0]).enumerate() {
                pass.fill(b as f32 + 1.0);
            }
        });
        let opts = Options {
            sampler: Sampler::Ddim { eta: 0.0 },
            steps: 1,
            guidance: 3.0,
            speech_guidance,
            unconditional,
            emotion: vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            first_seed: vec![0.0; 2],
            seed: 0,
        };
        let frames = 4;
        let mut guided = Guided::new(&ears, &opts, frames).unwrap();
        let (audio, text) = (vec![0.5f32; frames * 3], Some(vec![0.25f32; frames * 2]));
        guided.set_window(&audio, &text, &[0.0; 2]);
        let mut x0 = [0.0; 2 * 4];
        guided.predict_x0(&[0.0; 2 * 4], 0, &mut x0).unwrap();
        let (audio, text) = ears.into_calls().remove(0);
        let (a, t) = (frames * 3, frames * 2);
        let heard = (0..audio.len() / a)
            .map(|s| (audio[s * a..(s + 1) * a].to_vec(), text[s * t..(s + 1) * t].to_vec()));
        (heard.collect(), x0[0])
    }

    #[test]
    fn speech_guidance_adds_a_silent_pass_with_the_weights_of_its_formula() {
        let speech = (vec![0.5f32; 12], vec![0.25f32; 8]);
        let silence = (vec![0.0f32; 12], vec![0.0f32; 8]);
        // The paper's c, c∅: 3·1 − 2·2.
        assert_eq!(passes(1.0, Unconditional::Null), (vec![speech.clone(), speech.clone()], -1.0));
        // γₛ = γ: c, c∅∅ in two passes.
        assert_eq!(passes(3.0, Unconditional::Null), (vec![speech.clone(), silence.clone()], -1.0));
        // c, c∅, c∅∅ weighted γ, γₛ − γ, 1 − γₛ: 3·1 − 1·2 − 1·3.
        assert_eq!(passes(2.0, Unconditional::Null), (vec![speech.clone(), speech.clone(), silence], -2.0));
        let other = Unconditional::Emotion(vec![0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(passes(1.0, other).0, [speech.clone(), speech], "interpolation keeps the speech");
    }
}
