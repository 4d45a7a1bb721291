//! Training of the DiffuseStyleGesture / OHGesture denoiser: the diffusion loss of PEERS.md §B, AdamW and
//! resumable run folders, over one of two [`Engine`]s ([`engine::open`]):
//!
//! * the CPU: a forward pass that records what it needs ([`Tape`]) and a hand-written backward pass
//!   ([`backward()`]) over [`model::Weights`], on the workspace's own kernels;
//! * burn (cargo feature `burn`; `wgpu` for GPUs): the reference network `model::net::Net` with burn's
//!   autodiff and AdamW, on one device or the batch split across several.
//!
//! Both save the same checkpoint (weights and AdamW moments by tensor name), so a run moves between them.
//!
//! * [`WindowSource`]: what a dataset implements; [`InMemoryWindows`] holds windows in memory.
//! * [`train()`]: the training loop with checkpoints, validation, logs and exact resume; the run folder
//!   layout is in [`run_dir`].
//! * [`train_on_dataset`]: a run on a dataset folder of `data::prepare`, as `ohgesture train` starts it.
//!
//! ```no_run
//! # fn demo(data: &dyn train::WindowSource, valid: Option<&dyn train::WindowSource>) -> train::Result<()> {
//! use std::sync::atomic::AtomicBool;
//! let config = train::TrainConfig::read("train.toml".as_ref())?;
//! let stop = AtomicBool::new(false); // set by a Ctrl-C handler: save and return
//! let devices = [model::DeviceSpec::Cpu];
//! let opts = train::TrainOptions { resume: false, init: None, stats: None, stop: &stop, deadline: None, devices: &devices };
//! let summary = train::train(data, valid, &config, "RUN".as_ref(), opts, &mut |p| {
//!     println!("step {}/{}: loss {:.4} ({:.1} samples/s)", p.step, p.steps, p.loss, p.samples_per_s)
//! })?;
//! println!("stopped at step {} (stopped early: {})", summary.step, summary.stopped);
//! # Ok(()) }
//! ```

mod adamw;
mod attention;
mod backward;
mod batcher;
mod config;
pub mod dataset;
pub mod engine;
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
pub use batcher::Dropout;
pub use config::TrainConfig;
pub use dataset::{train_on_dataset, DatasetRun};
pub use engine::Engine;
pub use error::{Error, Result};
pub use loss::{forward_process, huber_loss, noisy, Objective};
pub use model::Batch;
pub use rng::{epoch_order, random_stream, StepRng};
pub use splitmix::SplitMix64;
pub use tape::Tape;
pub use trainer::{train, Progress, Summary, TrainOptions};
pub use window::{InMemoryWindows, WindowDims, WindowRef, WindowSource};
