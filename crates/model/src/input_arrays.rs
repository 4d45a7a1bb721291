//! Network inputs held in memory, as the peers' golden files and `ohgesture denoise` store them: one
//! `.npz` with `x`, `t`, `seed`, `style`, `audio`, and optionally `text` and `mask_local` (shapes as in
//! [`Inputs`]).

use crate::{Error, Inputs, Result, View};
use fileio::Array;
use std::path::Path;

/// The arrays of one batch of inputs, each with the shape it was stored with.
#[derive(Debug, Clone, PartialEq)]
pub struct InputArrays {
    pub x: Array<f32>,
    pub t: Array<i64>,
    pub seed: Array<f32>,
    pub style: Array<f32>,
    pub audio: Array<f32>,
    pub text: Option<Array<f32>>,
    pub mask_local: Option<Array<bool>>,
}

impl InputArrays {
    /// Reads the members of `path`; shapes are checked by [`InputArrays::inputs`] and
    /// [`crate::Denoiser::check`].
    pub fn read_npz(path: &Path) -> Result<Self> {
        let mut npz = fileio::Npz::open(path)?;
        let x = npz.array::<f32>("x")?;
        if x.shape.len() != 4 {
            let message = format!("{}: shape {:?}, expected (B, features, 1, F)", path.display(), x.shape);
            return Err(Error::input("x", message));
        }
        let text = if npz.contains("text") { Some(npz.array::<f32>("text")?) } else { None };
        let mask_local =
            if npz.contains("mask_local") { Some(npz.array::<bool>("mask_local")?) } else { None };
        Ok(Self {
            x,
            t: npz.array::<i64>("t")?,
            seed: npz.array::<f32>("seed")?,
            style: npz.array::<f32>("style")?,
            audio: npz.array::<f32>("audio")?,
            text,
            mask_local,
        })
    }

    pub fn batch(&self) -> usize {
        self.x.shape[0]
    }

    pub fn frames(&self) -> usize {
        *self.x.shape.last().expect("x has four axes")
    }

    /// The batch twice over, the first copy first: the guidance pair (c, c∅) as one batch.
    pub fn doubled(&self) -> Self {
        fn two<T: Clone>(a: &Array<T>) -> Array<T> {
            let mut shape = a.shape.clone();
            if let Some(b) = shape.first_mut() {
                *b *= 2;
            }
            Array { shape, data: [&a.data[..], &a.data[..]].concat() }
        }
        Self {
            x: two(&self.x),
            t: two(&self.t),
            seed: two(&self.seed),
            style: two(&self.style),
            audio: two(&self.audio),
            text: self.text.as_ref().map(two),
            mask_local: self.mask_local.as_ref().map(two),
        }
    }

    /// Borrowed views for [`crate::Denoiser::forward`]; an error naming the array whose shape does not
    /// have the dimensions an input has.
    pub fn inputs(&self) -> Result<Inputs<'_>> {
        fn view<'a, T, const N: usize>(name: &str, a: &'a Array<T>) -> Result<View<'a, T, N>> {
            View::from_shape(name, &a.data, &a.shape)
        }
        Ok(Inputs {
            x: view("x", &self.x)?,
            t: view("t", &self.t)?,
            seed: view("seed", &self.seed)?,
            style: view("style", &self.style)?,
            audio: view("audio", &self.audio)?,
            text: self.text.as_ref().map(|a| view("text", a)).transpose()?,
            mask_local: self.mask_local.as_ref().map(|a| view("mask_local", a)).transpose()?,
        })
    }
}
