//! Speech to timed words with Whisper, in plain Rust on the workspace's CPU kernels.
//!
//! * [`Recogniser::load`]: a Hugging Face Whisper folder (`config.json`, `tokenizer.json`,
//!   `model.safetensors`, optional `generation_config.json`), any size from tiny to large.
//! * [`Recogniser::transcribe`]: 16 kHz samples → segments and words with times, as openai-whisper's
//!   `transcribe(word_timestamps=True)` (30 s windows, temperature fallback, word timings from the
//!   alignment heads' cross-attention and dynamic time warping).
//! * [`write`]: the words as openai-whisper JSON, TextGrid or TSV, which the `text` crate reads back.
//!
//! Conventions: features are `n_mels × frames` at 100 frames per second; the encoder's output and the
//! decoder's activations are time-major `rows × d_model`; times are seconds from the audio's start.

mod config;
pub mod decode;
mod error;
pub mod mel;
pub mod model;
pub mod timing;
mod tokenizer;
mod transcribe;
pub mod write;

pub use config::{GenerationConfig, ModelFiles, WhisperConfig};
pub use error::{Error, Result};
pub use tokenizer::{Specials, Tokenizer};
pub use transcribe::{Asr, Options, Recogniser, Segment, Transcription};
