//! Local poses: per-frame, per-joint local rotations and translations, the input of forward kinematics.

use glam::{DQuat, DVec3};

/// A motion as local transforms, `frames × joints`, frame-major: element `frame * joints + joint`.
///
/// `rot` is each joint's rotation relative to its parent (unit quaternions); `pos` is its translation
/// in the parent's frame, in file units (for a BVH: the OFFSET, or the position channels where the joint
/// has them; see [`crate::Bvh::local_pose`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalPose {
    pub joints: usize,
    pub frames: usize,
    pub rot: Vec<DQuat>,
    pub pos: Vec<DVec3>,
}

impl LocalPose {
    /// Index of (`frame`, `joint`) in `rot` and `pos`.
    pub fn index(&self, frame: usize, joint: usize) -> usize {
        frame * self.joints + joint
    }

    /// The local rotations of one frame (`joints` long).
    pub fn frame_rot(&self, frame: usize) -> &[DQuat] {
        &self.rot[frame * self.joints..(frame + 1) * self.joints]
    }

    /// The local translations of one frame (`joints` long).
    pub fn frame_pos(&self, frame: usize) -> &[DVec3] {
        &self.pos[frame * self.joints..(frame + 1) * self.joints]
    }
}
