//! Window-by-window generation: one [`Session`] walks the windows of a sequence in order, so speech
//! that arrives over time (a stream) is generated as soon as each window's conditions are known, with
//! exactly the result [`crate::generate`] gives on the whole input.

use crate::guided::Guided;
use crate::stitch::{frames_major, Timeline};
use crate::{input_error, Error, Options, Unconditional};
use diffusion::{GaussianNoise, Reverse, Schedule};

/// The sampler state carried from window to window: the noise stream, the stitched timeline and the
/// seed of the next window.
pub struct Session<'a> {
    schedule: Schedule,
    sampler: diffusion::Sampler,
    rng: GaussianNoise,
    guided: Guided<'a>,
    timeline: Timeline,
    first_seed: Vec<f32>,
    window: usize,
    features: usize,
    next: usize,
}

impl<'a> Session<'a> {
    /// Checks `opts` against the network and prepares the first window.
    pub fn new(net: &'a dyn model::Predictor, opts: &Options) -> Result<Self, Error> {
        let config = net.config();
        check_options(config, opts)?;
        let n = &config.network;
        Ok(Self {
            schedule: Schedule::cosine(config.diffusion_steps).with_steps(opts.steps)?,
            sampler: opts.sampler,
            rng: GaussianNoise::new(opts.seed),
            guided: Guided::new(net, opts, n.frames)?,
            timeline: Timeline::new(n.frames, n.seed_frames, n.features),
            first_seed: opts.first_seed.clone(),
            window: n.frames,
            features: n.features,
            next: 0,
        })
    }

    /// Index of the next window.
    pub fn window_index(&self) -> usize {
        self.next
    }

    /// Reverse steps per window.
    pub fn steps(&self) -> usize {
        self.schedule.len()
    }

    /// Samples the next window from its conditions, audio `(window, audio_dim)` and text
    /// `(window, text_dim)` for text models, and returns the normalised `(frames, features)` frames it
    /// finished (see [`Timeline::push`]). `on_step` gets the steps done so far.
    pub fn window(
        &mut self,
        audio: &[f32],
        text: &Option<Vec<f32>>,
        mut on_step: impl FnMut(usize),
    ) -> Result<Vec<f32>, Error> {
        let seed = if self.next == 0 { self.first_seed.as_slice() } else { self.timeline.seed() };
        self.guided.set_window(audio, text, seed);
        let len = self.features * self.window;
        let mut reverse = Reverse::new(&self.schedule, self.sampler, len, &mut self.rng);
        let mut x0 = vec![0f32; len];
        while let Some(t_model) = reverse.timestep() {
            self.guided.predict_x0(reverse.x_t(), t_model, &mut x0)?;
            reverse.step(&x0, &mut self.rng);
            on_step(reverse.steps_done());
        }
        let window = reverse.into_sample();
        self.next += 1;
        Ok(self.timeline.push(frames_major(&window, self.features, self.window)))
    }

    /// The frames still pending after the last window.
    pub fn finish(self) -> Vec<f32> {
        self.timeline.finish()
    }
}

fn check_options(config: &model::ModelConfig, opts: &Options) -> Result<(), Error> {
    let n = &config.network;
    if opts.emotion.len() != config.styles() {
        return Err(input_error(
            "emotion",
            format!("{} weights, the checkpoint has {} emotions", opts.emotion.len(), config.styles()),
        ));
    }
    if let Unconditional::Emotion(e) = &opts.unconditional {
        if e.len() != config.styles() {
            return Err(input_error("emotion", format!("{} interpolation weights", e.len())));
        }
    }
    if opts.first_seed.len() != n.seed_frames * n.features {
        return Err(input_error(
            "seed",
            format!("{} values, expected {} frames × {}", opts.first_seed.len(), n.seed_frames, n.features),
        ));
    }
    if !opts.guidance.is_finite() {
        return Err(input_error("guidance", format!("{} is not a finite number", opts.guidance)));
    }
    let speech = opts.speech_guidance;
    if !speech.is_finite() {
        return Err(input_error("speech_guidance", format!("{speech} is not a finite number")));
    }
    if speech != 1.0 && config.speech_mask_prob == 0.0 {
        let why = format!("{speech} needs a network trained with the null speech ([model] speech_mask_prob > 0 in train.toml); this one never heard silence in place of speech, so give 1");
        return Err(input_error("speech_guidance", why));
    }
    if speech != 1.0 && opts.unconditional != Unconditional::Null {
        return Err(input_error("speech_guidance", format!("{speech}: emotion interpolation takes 1")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake::Recorder;
    use crate::Sampler;

    /// The timesteps one window of `steps` steps asks the network for, on a network trained on a
    /// 1000-step schedule whose timestep table has 5000 rows (the peers' sizes).
    fn timesteps(sampler: Sampler, steps: usize) -> Result<Vec<i64>, Error> {
        let mut config = model::ModelConfig::default();
        assert_eq!((config.diffusion_steps, config.network.timestep_table), (1000, 5000));
        let n = &mut config.network;
        (n.features, n.seed_frames, n.frames) = (2, 1, 3);
        (config.audio.dim, config.text.dim) = (1, 1);
        // Records the timestep of each call; predicts zeros.
        let clock = Recorder::new(config, |inp| inp.t.data()[0], |_, out| out.fill(0.0));
        let opts = Options {
            sampler,
            steps,
            guidance: 1.0,
            speech_guidance: 1.0,
            unconditional: Unconditional::Null,
            emotion: vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            first_seed: vec![0.0; 2],
            seed: 0,
        };
        let mut session = Session::new(&clock, &opts)?;
        session.window(&[0.0; 3], &Some(vec![0.0; 3]), |_| {})?;
        Ok(clock.into_calls())
    }

    #[test]
    fn samplers_ask_for_the_timesteps_the_network_was_trained_on() {
        let ddpm = timesteps(Sampler::Ddpm, 1000).unwrap();
        assert_eq!(ddpm, (0..1000).rev().collect::<Vec<i64>>(), "not the timestep table's 5000 rows");
        let ddim = timesteps(Sampler::Ddim { eta: 0.5 }, 25).unwrap();
        assert_eq!(ddim, (0..25).rev().map(|i| 40 * i).collect::<Vec<i64>>());
        let err = timesteps(Sampler::Ddpm, 1001).unwrap_err().to_string();
        assert!(err.contains("1 to 1000"), "{err}");
    }
}
