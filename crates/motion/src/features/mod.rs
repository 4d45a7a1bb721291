//! The 1141-d ZeroEGGS gesture features of DiffuseStyleGesture, both directions (PEERS.md §C.2, §D.2).
//!
//! * [`encode_bvh`]: a BVH of the ZeroEGGS skeleton (joints matched by name) → `frames × 1141` values,
//!   at the file's rate or another one ([`FrameRate`]).
//! * [`decode()`]: denormalised frames → a BVH in the peers' layout (Savitzky-Golay smoothing, 6-d
//!   rotations orthogonalised, root rebuilt), at any frame rate.
//! * [`layout`]: where each field sits; [`crate::stats`] normalises.

pub mod decode;
pub mod encode;
pub mod layout;
pub mod peer_text;
pub mod still;
pub mod zquat;

pub use decode::{decode, DecodeOptions};
pub use encode::{encode_bvh, encode_pose, Encoded, FrameRate};
pub use still::still_pose;

/// Why features could not be computed or turned back into motion.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    #[error(transparent)]
    Skeleton(#[from] crate::zeggs::SkeletonMismatch),
    #[error("a pose of {0} joints is not on the 75-joint ZeroEGGS skeleton")]
    Joints(usize),
    #[error("the motion has no frames")]
    NoFrames,
    #[error("frame time {0} s is not positive and finite")]
    FrameTime(f64),
    #[error("frame rate {0} fps is not positive and finite")]
    Fps(f64),
    #[error("{0} values are not whole frames of {dims} features", dims = layout::DIMS)]
    Shape(usize),
    #[error("feature {col} of frame {row} is {value}")]
    NotFinite { row: usize, col: usize, value: f64 },
    /// Starts with the setting's name, as the CLI spells it (see [`FeatureError::setting`]).
    #[error(
        "repeat-frames needs an output rate that is a whole multiple of the input rate, \
         not {output_fps} fps from {input_fps} fps"
    )]
    Repeat { input_fps: f64, output_fps: f64 },
    #[error(transparent)]
    Bvh(#[from] crate::BvhError),
}

impl FeatureError {
    /// The setting at fault, where one is (its message starts with the name).
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            FeatureError::Repeat { .. } => Some("repeat-frames"),
            _ => None,
        }
    }
}

fn check_fps(fps: f64) -> Result<f64, FeatureError> {
    if fps.is_finite() && fps > 0.0 {
        Ok(fps)
    } else {
        Err(FeatureError::Fps(fps))
    }
}
