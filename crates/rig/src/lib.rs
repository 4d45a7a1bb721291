//! Characters for the motion: binary glTF 2.0 export of a BVH (skeleton nodes, one animation, and a
//! procedural mannequin skinned to the skeleton), which Blender, Unity (glTFast), Unreal, three.js and
//! every glTF viewer import; and retargeting onto other humanoid rigs ([`retarget`], with the
//! humanoid bones of [`humanoid`]).
//!
//! ```no_run
//! let bvh = motion::Bvh::read("take.bvh", motion::ReadOptions::default())?;
//! rig::write_glb(&bvh, &rig::GlbOptions::default(), "take.glb".as_ref())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod character;
mod glb;
pub mod humanoid;
mod mannequin;
mod retarget;

pub use character::Character;
pub use glb::{to_glb, write_glb, GlbOptions, MeshKind};
pub use humanoid::RigMap;
pub use mannequin::SkinnedMesh;
pub use retarget::{retarget, Report};

/// Why a file could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("the motion has no frames or no joints")]
    Empty,
    #[error("{0} joints: glTF skins index joints with 16 bits (at most 65535)")]
    TooManyJoints(usize),
    #[error("unit {0} m per BVH unit: expected a positive number")]
    Unit(f64),
    #[error("{0} bytes: a binary glTF holds at most 4 GiB")]
    TooLarge(usize),
    /// A .glb that cannot be read.
    #[error("{0}")]
    Glb(String),
    #[error("writing the glTF JSON: {0}")]
    Json(String),
    /// A humanoid map that does not fit its skeleton.
    #[error("{0}")]
    Map(String),
    #[error(transparent)]
    Bvh(#[from] motion::BvhError),
    #[error(transparent)]
    File(#[from] fileio::Error),
}
