//! One batch of network inputs in the frame-major layout of the dataset windows: what the training
//! tape and the burn network take (the peers' feature-major layout is [`crate::Inputs`]).

/// One batch. `B` = batch, `F` = frames.
#[derive(Clone, Copy)]
pub struct Batch<'a> {
    pub batch: usize,
    /// Noisy motion x_t, `(B, F, features)`.
    pub x_t: &'a [f32],
    /// Diffusion timestep per sample, below the timestep table size.
    pub t: &'a [usize],
    /// Seed motion per sample, flattened feature-major (`(B, features, seed_frames)`: `d·seed_frames + f`).
    pub seed: &'a [f32],
    /// Emotion weights, `(B, emotions)`.
    pub style: &'a [f32],
    /// Audio features, `(B, F, audio_dim)`.
    pub audio: &'a [f32],
    /// Word vectors, `(B, F, text_dim)`; used by text variants only.
    pub text: Option<&'a [f32]>,
    /// Condition dropout (PEERS.md §A.3), per sample: false zeroes the emotion embedding at its output
    /// (bias included).
    pub keep_style: &'a [bool],
    /// False zeroes the seed at the input of its Linear (its bias survives).
    pub keep_seed: &'a [bool],
}

impl<'a> Batch<'a> {
    /// Samples `range` of the batch as a batch of their own.
    pub fn samples(&self, range: std::ops::Range<usize>) -> Batch<'a> {
        let b = self.batch;
        let part = |v: &'a [f32]| {
            let n = v.len() / b;
            &v[range.start * n..range.end * n]
        };
        Batch {
            batch: range.len(),
            x_t: part(self.x_t),
            t: &self.t[range.clone()],
            seed: part(self.seed),
            style: part(self.style),
            audio: part(self.audio),
            text: self.text.map(part),
            keep_style: &self.keep_style[range.clone()],
            keep_seed: &self.keep_seed[range.clone()],
        }
    }
}
