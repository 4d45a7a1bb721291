//! Evaluation of generated gesture motion against reference motion.
//!
//! Definitions follow `reference/EVALUATION.md` (cited per module as §1.x):
//! * [`frechet`]: the Fréchet distance between Gaussian fits of two feature sets (FGD, §1.2), in f64 via
//!   symmetric eigendecompositions, with pytorch-fid's eps fallback.
//! * [`windows`]: z-normalised motion windows, the raw-space FGD features (§1.2).
//! * [`beat`]: beat consistency (EMAGE BC, §1.3) on the ZeroEGGS upper body.
//! * [`diversity`]: L1div and feature-space pair diversity (§1.4).
//! * [`smoothness`]: average jerk and acceleration (§1.5).
//! * [`histogram`]: speed histograms and the Hellinger distance (§1.5).
//! * [`emotion`]: emotion labels from file names and per-emotion MSE (§1.6).
//! * [`extractor`]: feature extractors for latent FGD: the GENEA convolutional [`autoencoder`] (trained
//!   with the hand-written [`nn`] toolkit) or PCA, with an emotion [`classifier`] (softmax MLP or naive
//!   Bayes), saved as safetensors checkpoints.
//! * [`take`]: joint positions from BVH (forward kinematics) and onsets from speech.
//! * [`report`]: everything over two folders, as JSON and a self-contained HTML page.

pub mod autoencoder;
pub mod beat;
mod checkpoint;
pub mod classifier;
pub mod diversity;
pub mod emotion;
mod error;
pub mod extractor;
pub mod frechet;
pub mod histogram;
pub mod nn;
pub mod positions;
pub mod report;
pub mod smoothness;
pub mod take;
pub mod windows;

pub use error::{Error, Result};
