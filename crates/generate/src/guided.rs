use crate::{Options, Unconditional};
use model::View;

/// The network on one window's conditions: x̂0 from x_t. With guidance γ ≠ 1 the conditional and
/// unconditional passes run as one batch of two and are blended with `diffusion::guide`.
pub struct Guided<'a> {
    net: &'a dyn model::Predictor,
    workspace: model::Workspace,
    batch: usize,
    gamma: f32,
    uncond: Vec<bool>,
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
        let batch = if opts.guidance == 1.0 { 1 } else { 2 };
        let mut style = opts.emotion.clone();
        let mut uncond = vec![false];
        if batch == 2 {
            match &opts.unconditional {
                Unconditional::Null => {
                    style.extend_from_slice(&opts.emotion);
                    uncond.push(true);
                }
                Unconditional::Emotion(e2) => {
                    style.extend_from_slice(e2);
                    uncond.push(false);
                }
            }
        }
        let features = net.config().network.features;
        Ok(Self {
            net,
            workspace: model::Workspace::default(),
            batch,
            gamma: opts.guidance,
            uncond,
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
        if self.batch == 2 {
            diffusion::guide(x0, &self.out[n..], self.gamma);
        }
        Ok(())
    }
}
