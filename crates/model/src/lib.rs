//! The DiffuseStyleGesture / OHGesture denoiser G(x_t, t, c) → x̂0 (PEERS.md §A) and its checkpoints.
//!
//! * [`ModelConfig`] / [`Variant`]: `config.toml`, every dimension, defaults = the published models.
//! * [`checkpoint`]: PyTorch `.pt` (a safe unpickler of our own), safetensors, the DSG ↔ OHGesture key
//!   map, checkpoint folders.
//! * [`Weights`] → [`Denoiser`]: the batched CPU forward pass on weights packed at load time
//!   (the [`kernels`] crate: AVX-512 or AVX2 tiles, the `gemm` crate elsewhere), its threads spinning
//!   through a pass ([`team`]), buffers reused through a [`Workspace`].
//! * [`net`] (cargo feature `burn`; `wgpu` adds the GPU backend): the network as burn modules, the
//!   reference definition that the CPU paths are tested against, for training and inference on any
//!   burn device.

pub mod attention;
mod batch;
pub mod checkpoint;
mod config;
mod denoiser;
mod device;
mod error;
mod init;
mod input_arrays;
mod linear;
#[cfg(feature = "burn")]
pub mod net;
mod predictor;
mod tensor;
mod view;
mod weights;

/// The CPU kernels, re-exported for the crates that build on the network (the training tape).
pub use kernels;
pub use kernels::team;

pub use batch::Batch;
pub use checkpoint::Checkpoint;
pub use config::{Audio, ModelConfig, Network, Text, Variant, EMOTIONS};
pub use denoiser::{Denoiser, Inputs, Workspace};
pub use device::DeviceSpec;
pub use error::{Error, Result};
pub use init::{rotary_inv_freq, timestep_table};
pub use input_arrays::InputArrays;
pub use predictor::{open_predictor, Predictor};
pub use tensor::{Tensor, TensorMap};
pub use view::View;
pub use weights::{EncoderLayer, LayerNorm, Linear, Weights};
