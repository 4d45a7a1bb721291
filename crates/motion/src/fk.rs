//! Forward kinematics: global rotations and positions from a [`LocalPose`], in f64.

use crate::pose::LocalPose;
use glam::{DQuat, DVec3};

/// Global rotation and position of every joint in every frame (index `frame * joints + joint`), by the
/// ZEGGS `quat.fk` recursion over joints in order (a parent before its children):
///
/// `gq_j = gq_p ⊗ lq_j`, `gp_j = gq_p ⊗ lp_j ⊗ gq_p* + gp_p`, and for a root `gq = lq`, `gp = lp`.
///
/// `parents` has one entry per joint (`pose.joints`); a parent index that is not smaller than its child's
/// is treated as a root, and only whole frames present in both `rot` and `pos` are computed, so malformed
/// input never panics. Positions are in the pose's (file) units.
pub fn fk(parents: &[Option<usize>], pose: &LocalPose) -> (Vec<DQuat>, Vec<DVec3>) {
    // Whole frames only, so inconsistent lengths never index out of range.
    let n = (pose.joints * pose.frames).min(pose.rot.len()).min(pose.pos.len());
    let n = n - n.checked_rem(pose.joints).unwrap_or(0);
    let mut grot = Vec::with_capacity(n);
    let mut gpos = Vec::with_capacity(n);
    for i in 0..n {
        let (frame_start, j) = (i - i % pose.joints, i % pose.joints);
        let (lq, lp) = (pose.rot[i], pose.pos[i]);
        match parents.get(j).copied().flatten().filter(|&p| p < j) {
            Some(p) => {
                let (pq, pp): (DQuat, DVec3) = (grot[frame_start + p], gpos[frame_start + p]);
                grot.push(pq * lq);
                gpos.push(pq * lp + pp);
            }
            None => {
                grot.push(lq);
                gpos.push(lp);
            }
        }
    }
    (grot, gpos)
}

/// World positions of End Sites, `frames × sites` (index `frame * sites + site`): for a site with
/// owner `p` and OFFSET `o`, `gq_p ⊗ o ⊗ gq_p* + gp_p`. `sites` is [`crate::Skeleton::end_sites`];
/// `grot`/`gpos` are [`fk`]'s output for `joints` joints. Owners out of range are skipped.
pub fn end_site_positions(
    sites: &[(usize, DVec3)],
    joints: usize,
    grot: &[DQuat],
    gpos: &[DVec3],
) -> Vec<DVec3> {
    let frames = grot.len().checked_div(joints).unwrap_or(0);
    let mut out = Vec::with_capacity(frames * sites.len());
    for f in 0..frames {
        for &(p, offset) in sites.iter().filter(|(p, _)| *p < joints) {
            let i = f * joints + p;
            out.push(grot[i] * offset + gpos[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_composes_rotations_and_offsets() {
        // Root at (1,0,0) turned 90° about Z; child one unit along x; grandchild one unit along x.
        let rz = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let pose = LocalPose {
            joints: 3,
            frames: 1,
            rot: vec![rz, rz, DQuat::IDENTITY],
            pos: vec![DVec3::X, DVec3::X, DVec3::X],
        };
        let (grot, gpos) = fk(&[None, Some(0), Some(1)], &pose);
        assert!((gpos[1] - DVec3::new(1.0, 1.0, 0.0)).length() < 1e-15);
        // The child is turned 180° in total, so the grandchild goes back along −x.
        assert!((gpos[2] - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-15);
        assert!(grot[2].angle_between(rz * rz) < 1e-12);
        let sites = end_site_positions(&[(2, DVec3::new(0.0, 2.0, 0.0))], 3, &grot, &gpos);
        assert!((sites[0] - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-15);
    }

    #[test]
    fn frames_are_independent_and_bad_parents_do_not_panic() {
        let pose = LocalPose {
            joints: 2,
            frames: 2,
            rot: vec![DQuat::IDENTITY; 4],
            pos: vec![DVec3::X, DVec3::Y, DVec3::Z, DVec3::Y],
        };
        let (_, gpos) = fk(&[None, Some(0)], &pose);
        assert_eq!(gpos, vec![DVec3::X, DVec3::X + DVec3::Y, DVec3::Z, DVec3::Z + DVec3::Y]);
        let (_, gpos) = fk(&[Some(1), Some(5)], &pose);
        assert_eq!(gpos[..2], [DVec3::X, DVec3::Y]);
    }
}
