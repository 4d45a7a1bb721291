//! Where each field sits in the 1141-d DiffuseStyleGesture frame vector (PEERS.md §C.2).
//!
//! Blocks are joint-major (joint 0's values, then joint 1's, …), joints in ZeroEGGS order
//! ([`crate::zeggs::JOINT_NAMES`]). Positions in cm, velocities per second, angles in radians.

use crate::zeggs::JOINT_COUNT as J;
use std::ops::Range;

/// Projected Spine2 position on the ground (x, 0, z), cm.
pub const ROOT_POS: Range<usize> = 0..3;
/// Yaw-only root rotation quaternion (w, x, y, z).
pub const ROOT_ROT: Range<usize> = 3..7;
/// Root velocity in the previous frame's root frame, cm/s.
pub const ROOT_VEL: Range<usize> = 7..10;
/// Root angular velocity (scaled axis) in the previous frame's root frame, rad/s.
pub const ROOT_VRT: Range<usize> = 10..13;
/// Local joint positions (the root's relative to the root frame), cm, 3 per joint.
pub const LPOS: Range<usize> = 13..13 + 3 * J;
/// First two columns of each local rotation matrix, [c0x c0y c0z c1x c1y c1z] per joint.
pub const LTXY: Range<usize> = LPOS.end..LPOS.end + 6 * J;
/// Local joint velocities, cm/s, 3 per joint.
pub const LVEL: Range<usize> = LTXY.end..LTXY.end + 3 * J;
/// Local angular velocities (scaled axis), rad/s, 3 per joint.
pub const LVRT: Range<usize> = LVEL.end..LVEL.end + 3 * J;
/// Direction to the clip's median gaze point in the root frame (not normalised, about 100 cm long).
pub const GAZE_DIR: Range<usize> = LVRT.end..LVRT.end + 3;
/// Dimensions of one frame.
pub const DIMS: usize = GAZE_DIR.end;

/// Every block with its name, in order.
pub const BLOCKS: [(&str, Range<usize>); 9] = [
    ("root_pos", ROOT_POS),
    ("root_rot", ROOT_ROT),
    ("root_vel", ROOT_VEL),
    ("root_vrt", ROOT_VRT),
    ("lpos", LPOS),
    ("ltxy", LTXY),
    ("lvel", LVEL),
    ("lvrt", LVRT),
    ("gaze_dir", GAZE_DIR),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_tile_the_1141_dims_at_the_peers_offsets() {
        assert_eq!(DIMS, 1141);
        assert_eq!(
            (LPOS.start, LTXY.start, LVEL.start, LVRT.start, GAZE_DIR.start),
            (13, 238, 688, 913, 1138)
        );
        let mut next = 0;
        for (_, r) in BLOCKS {
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(next, DIMS);
    }
}
