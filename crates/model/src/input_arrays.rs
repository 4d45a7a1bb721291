//! Network inputs held in memory, as the peers' golden files and `ohgesture denoise` store them: one
//! `.npz` with `x`, `t`, `seed`, `style`, `audio`, and optionally `text` and `mask_local` (shapes as in
//! [`Inputs`]).

use crate::{Error, Inputs, Result};
use std::path::Path;

/// The arrays of one batch of inputs; `shape` is that of `x`, `(B, features, 1, F)`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputArrays {
    pub shape: Vec<usize>,
    pub x: Vec<f32>,
    pub t: Vec<i64>,
    pub seed: Vec<f32>,
    pub style: Vec<f32>,
    pub audio: Vec<f32>,
    pub text: Option<Vec<f32>>,
    pub mask_local: Option<Vec<bool>>,
}

impl InputArrays {
    /// Reads the members of `path`; lengths are checked later, by [`crate::Denoiser::check`].
    pub fn read_npz(path: &Path) -> Result<Self> {
        let mut npz = fileio::Npz::open(path)?;
        let x = npz.array::<f32>("x")?;
        if x.shape.len() < 2 {
            let message = format!("{}: shape {:?}, expected (B, features, 1, F)", path.display(), x.shape);
            return Err(Error::input("x", message));
        }
        let text = if npz.contains("text") { Some(npz.array::<f32>("text")?.data) } else { None };
        let mask_local =
            if npz.contains("mask_local") { Some(npz.array::<bool>("mask_local")?.data) } else { None };
        Ok(Self {
            shape: x.shape,
            x: x.data,
            t: npz.array::<i64>("t")?.data,
            seed: npz.array::<f32>("seed")?.data,
            style: npz.array::<f32>("style")?.data,
            audio: npz.array::<f32>("audio")?.data,
            text,
            mask_local,
        })
    }

    pub fn batch(&self) -> usize {
        self.shape[0]
    }

    pub fn frames(&self) -> usize {
        *self.shape.last().expect("x has at least two axes")
    }

    /// The batch twice over, the first copy first: the guidance pair (c, c∅) as one batch.
    pub fn doubled(&self) -> Self {
        fn two<T: Clone>(v: &[T]) -> Vec<T> {
            [v, v].concat()
        }
        let mut shape = self.shape.clone();
        shape[0] *= 2;
        Self {
            shape,
            x: two(&self.x),
            t: two(&self.t),
            seed: two(&self.seed),
            style: two(&self.style),
            audio: two(&self.audio),
            text: self.text.as_deref().map(two),
            mask_local: self.mask_local.as_deref().map(two),
        }
    }

    /// Borrowed views for [`crate::Denoiser::forward`].
    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            batch: self.batch(),
            frames: self.frames(),
            x: &self.x,
            t: &self.t,
            seed: &self.seed,
            style: &self.style,
            audio: &self.audio,
            text: self.text.as_deref(),
            mask_local: self.mask_local.as_deref(),
        }
    }
}
