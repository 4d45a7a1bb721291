//! Corpora and datasets: the ZeroEGGS layout, `prepare` (a corpus → a training dataset) and reading
//! the dataset back as zero-copy windows.
//!
//! * [`layout`]: take names `NNN_Style_k[_mirror]_x_r`, their speech and transcripts, emotions
//!   ([`styles`]) and splits ([`info`], ZeroEGGS `info.csv`).
//! * [`prepare()`]: per take 1141-d motion features at 20 fps, audio features (acoustic or WavLM) and
//!   word vectors per frame, cached per take ([`cache`]) so runs are resumable and incremental; f64
//!   statistics over the training split; 88-frame windows every 10 frames.
//! * [`Dataset`]: `manifest.json` ([`manifest`]), `stats.safetensors` and memory-mapped little-endian
//!   f32 shards per split; [`Dataset::window`] returns slices into them.
//! * [`testkit`]: generated takes on the ZeroEGGS skeleton for tests.

pub mod cache;
mod dataset;
mod error;
pub mod info;
pub mod inputs;
pub mod layout;
pub mod manifest;
mod mapped;
mod prepare;
pub mod shards;
pub mod styles;
pub mod take;
pub mod testkit;
pub mod transcripts;

pub use dataset::{Dataset, Window};
pub use error::{Error, Result};
pub use layout::{Split, Take, TakeName};
pub use manifest::{window_count, Clip, Manifest};
pub use mapped::MappedF32;
pub use prepare::{prepare, PrepareOptions, Report};
pub use styles::StyleMap;
pub use take::{AudioEncoder, FeatureOptions, TextVectors};
pub use transcripts::Transcriber;
