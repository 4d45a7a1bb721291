//! Between BVH channel values and [`LocalPose`]s.

use super::{Bvh, BvhError};
use crate::pose::LocalPose;
use crate::rotation::{axis_quat, euler_twin, quat_to_euler, EulerOrder};
use crate::skeleton::Skeleton;
use glam::{DQuat, DVec3};

/// Where one joint's channels sit on a motion line: (column, axis) of its rotation channels in listed
/// order, and of its position channels.
struct Layout {
    rot: Vec<(usize, usize)>,
    pos: Vec<(usize, usize)>,
}

fn layouts(skeleton: &Skeleton) -> Vec<Layout> {
    skeleton
        .joints
        .iter()
        .zip(skeleton.channel_starts())
        .map(|(joint, start)| {
            let columns =
                joint.channels.iter().enumerate().map(|(k, c)| (start + k, c.axis(), c.is_rotation()));
            let (rot, pos): (Vec<_>, Vec<_>) = columns.partition(|&(_, _, is_rot)| is_rot);
            Layout {
                rot: rot.into_iter().map(|(c, a, _)| (c, a)).collect(),
                pos: pos.into_iter().map(|(c, a, _)| (c, a)).collect(),
            }
        })
        .collect()
}

/// The Euler order used to write a joint's rotation channels: its listed rotation axes, completed with
/// the missing ones in X, Y, Z order (only the listed ones are written).
fn write_order(rot: &[(usize, usize)]) -> EulerOrder {
    let listed: Vec<usize> = rot.iter().map(|&(_, a)| a).collect();
    let missing = (0..3).filter(|a| !listed.contains(a));
    let axes: Vec<usize> = listed.iter().copied().chain(missing).collect();
    EulerOrder([axes[0], axes[1], axes[2]])
}

impl Bvh {
    /// Local rotations and translations of every joint in every frame.
    ///
    /// * Rotation: the product of the joint's rotation channels in listed order,
    ///   `q_A(a) ⊗ q_B(b) ⊗ q_C(c)` with degrees turned into radians (ZEGGS `quat.from_euler`, so the
    ///   quaternion signs match it); identity for a joint without rotation channels.
    /// * Translation: the OFFSET, except that each position channel *replaces* its component of the
    ///   OFFSET (ZEGGS `bvh.load` semantics; for the usual root with all three, the OFFSET is ignored).
    pub fn local_pose(&self) -> LocalPose {
        let joints = &self.skeleton.joints;
        let layouts = layouts(&self.skeleton);
        let frames = self.frames();
        let mut rot = Vec::with_capacity(frames * joints.len());
        let mut pos = Vec::with_capacity(frames * joints.len());
        for frame in 0..frames {
            let row = self.frame(frame);
            for (joint, layout) in joints.iter().zip(&layouts) {
                let q = layout
                    .rot
                    .iter()
                    .fold(DQuat::IDENTITY, |q, &(c, axis)| q * axis_quat(axis, row[c].to_radians()));
                let mut p = joint.offset;
                for &(c, axis) in &layout.pos {
                    p[axis] = row[c];
                }
                rot.push(q);
                pos.push(p);
            }
        }
        LocalPose { joints: joints.len(), frames, rot, pos }
    }

    /// A BVH of `pose` on `skeleton` (which gives names, OFFSETs, End Sites and channel layouts).
    ///
    /// Each joint's rotation is written as Euler angles (degrees) in its own rotation-channel order
    /// ([`crate::rotation::quat_to_euler`]), kept continuous from frame to frame: of the two Euler
    /// solutions the one nearer the previous frame, each angle within 180° of its previous value, so
    /// tracks do not jump at ±180° or flip through gimbal lock. A joint with fewer than three rotation
    /// channels keeps only the angles it lists (exact when the rotation has no component about the
    /// missing axes). Position channels get the translation's components.
    pub fn from_local_pose(
        skeleton: &Skeleton,
        pose: &LocalPose,
        frame_time_s: f64,
    ) -> Result<Bvh, BvhError> {
        let n = pose.joints * pose.frames;
        if pose.joints != skeleton.joints.len() || pose.rot.len() != n || pose.pos.len() != n {
            return Err(BvhError::Invalid(format!(
                "a pose of {} joints × {} frames ({} rotations, {} translations) does not fit a skeleton of {} joints",
                pose.joints,
                pose.frames,
                pose.rot.len(),
                pose.pos.len(),
                skeleton.joints.len()
            )));
        }
        let layouts = layouts(skeleton);
        let columns = skeleton.channel_count();
        let mut values = vec![0.0; pose.frames * columns];
        for frame in 0..pose.frames {
            let (done, row) = values.split_at_mut(frame * columns);
            let prev = (frame > 0).then(|| &done[(frame - 1) * columns..]);
            for (j, layout) in layouts.iter().enumerate() {
                let i = pose.index(frame, j);
                write_joint(layout, pose.rot[i], pose.pos[i], prev, row);
            }
        }
        let bvh = Bvh { skeleton: skeleton.clone(), frame_time_s, values };
        bvh.check_writable()?;
        Ok(bvh)
    }
}

/// One joint's channel values of one frame into `row`, keeping angles continuous with `prev` (the
/// previous row): see [`pick_solution`], then each angle is moved by whole turns to within 180° of its
/// previous value.
fn write_joint(layout: &Layout, q: DQuat, p: DVec3, prev: Option<&[f64]>, row: &mut [f64]) {
    if !layout.rot.is_empty() {
        let euler = pick_solution(layout, quat_to_euler(write_order(&layout.rot), q), prev);
        for (&(c, _), angle_rad) in layout.rot.iter().zip(euler) {
            let mut deg = wrap_rad(angle_rad).to_degrees();
            if let Some(prev) = prev {
                deg += 360.0 * ((prev[c] - deg) / 360.0).round();
            }
            row[c] = deg;
        }
    }
    for &(c, axis) in &layout.pos {
        row[c] = p[axis];
    }
}

/// Of the two Euler solutions of a rotation ([`euler_twin`]): for a joint with fewer than three
/// rotation channels, the one whose unlisted angles are smallest (they are dropped); otherwise the one
/// nearer the previous frame's angles, or `first` on the first frame.
fn pick_solution(layout: &Layout, first: [f64; 3], prev: Option<&[f64]>) -> [f64; 3] {
    let twin = euler_twin(first);
    let listed = layout.rot.len();
    let cost = |e: &[f64; 3]| -> f64 {
        match prev {
            _ if listed < 3 => e[listed..].iter().map(|&a| wrap_rad(a).abs()).sum(),
            Some(prev) => {
                layout.rot.iter().zip(e).map(|(&(c, _), &a)| wrap_rad(a - prev[c].to_radians()).abs()).sum()
            }
            None => 0.0,
        }
    };
    if cost(&twin) < cost(&first) {
        twin
    } else {
        first
    }
}

/// An angle moved by whole turns into `[−π, π)`.
fn wrap_rad(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}
