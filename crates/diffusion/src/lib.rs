//! Gaussian diffusion for denoisers that predict x̂0, as DiffuseStyleGesture and OHGesture use it
//! (guided-diffusion's `GaussianDiffusion` with `predict_xstart=True`, `sigma_small=True`).
//!
//! * [`Schedule`]: the cosine β schedule over T steps in f64, and any respaced subset of it.
//! * [`ddpm_step`] / [`ddim_step`]: one reverse step from x_t and x̂0, computed in f32 with the
//!   schedule's coefficients cast to f32, exactly as the peers' sampler multiplies them.
//! * [`Reverse`]: the reverse process one step at a time, the caller running its network between
//!   steps; [`guide`] blends conditional and unconditional x̂0 (classifier-free guidance).
//! * [`GaussianNoise`]: a seeded, portable normal generator, so a `--seed` gives the same motion anywhere.
//!
//! Arrays are flat `f32` slices of one sample (any layout: the step maths is element-wise).

mod noise;
mod schedule;
mod step;

pub use noise::GaussianNoise;
pub use schedule::{space_timesteps, Schedule};
pub use step::{ddim_step, ddpm_step, guide, Reverse, Sampler};

/// Invalid sampler settings.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum Error {
    /// A setting out of its range. `name` is the setting (`steps`, `eta`), spelt as the command line's
    /// flags and the service's fields spell it; the message starts with it.
    #[error("{name} {value}: expected {expected}")]
    InvalidSetting { name: &'static str, value: String, expected: String },
}

impl Error {
    /// The setting at fault.
    pub fn setting(&self) -> &'static str {
        match self {
            Error::InvalidSetting { name, .. } => name,
        }
    }
}
