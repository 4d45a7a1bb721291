//! Training of the DiffuseStyleGesture / OHGesture denoiser on the CPU, without an autodiff framework: a
//! forward pass that records what it needs ([`Tape`]), a hand-written backward pass ([`backward()`]) over
//! the same [`model::Weights`], the diffusion loss of PEERS.md §B, AdamW, and resumable run folders.
//!
//! * [`WindowSource`]: what a dataset implements; [`InMemoryWindows`] holds windows in memory.
//! * [`train()`]: the training loop with checkpoints, validation, logs and exact resume.

mod adamw;
mod attention;
mod backward;
mod batcher;
mod config;
mod error;
pub mod log;
mod loss;
mod ops;
pub mod params;
mod plot;
mod rng;
pub mod run_dir;
mod tape;
mod trainer;
mod window;

pub use adamw::{AdamW, AdamWConfig};
pub use backward::{backward, Scratch};
pub use config::TrainConfig;
pub use error::{Error, Result};
pub use loss::{forward_process, huber_loss, noisy};
pub use rng::{epoch_order, SplitMix, StepRng};
pub use tape::{Batch, Tape};
pub use trainer::{train, Progress, Summary, TrainOptions};
pub use window::{InMemoryWindows, WindowDims, WindowRef, WindowSource};
