//! Motion: skeletons, BVH, rotations, forward kinematics, ZeroEGGS features.
//!
//! * [`Skeleton`], [`Joint`], [`Channel`]: a hierarchy in file order, a parent before its children.
//! * [`Bvh`]: read ([`Bvh::read`], [`Bvh::parse`]) and write ([`Bvh::write`], `to_string`) BVH files;
//!   [`Bvh::local_pose`] / [`Bvh::from_local_pose`] convert between channel values and a [`LocalPose`].
//! * [`rotation`]: Euler angles in all six orders (as BVH means them), quaternions, matrices, 6-d.
//! * [`fk()`]: global rotations and positions; [`resample`]: another frame rate by slerp.

pub mod bvh;
pub mod fk;
pub mod pose;
pub mod resample;
pub mod rotation;
pub mod skeleton;

pub mod features;
pub mod savgol;
pub mod stats;
pub mod zeggs;

pub use bvh::{Bvh, BvhError, ReadOptions, SyntaxError};
pub use fk::fk;
pub use pose::LocalPose;
pub use skeleton::{Channel, Joint, Skeleton};
