//! Gaussian diffusion for denoisers that predict x̂0, as DiffuseStyleGesture and OHGesture use it
//! (guided-diffusion's `GaussianDiffusion` with `predict_xstart=True`, `sigma_small=True`).
//!
//! * [`Schedule`]: the cosine β schedule over T steps in f64, and any respaced subset of it.
//! * [`ddpm_step`] / [`ddim_step`]: one reverse step from x_t and x̂0, computed in f32 with the
//!   schedule's coefficients cast to f32, exactly as the peers' sampler multiplies them.
//! * [`sample`]: the reverse loop over a [`Denoiser`], with classifier-free guidance ([`guide`]).
//! * [`GaussianNoise`]: a seeded, portable normal generator, so a `--seed` gives the same motion anywhere.
//!
//! Arrays are flat `f32` slices of one sample (any layout: the step maths is element-wise).

mod noise;
mod schedule;
mod step;

pub use noise::GaussianNoise;
pub use schedule::{space_timesteps, Schedule};
pub use step::{ddim_step, ddpm_step, guide, sample, Denoiser, Sampler};

/// Invalid sampler settings, named by the option a user gives.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum Error {
    #[error("--steps {requested}: must be between 1 and the {available} steps of the schedule")]
    Steps { requested: usize, available: usize },
    #[error("--eta {0}: must be a finite number between 0 and 1")]
    Eta(f64),
}
