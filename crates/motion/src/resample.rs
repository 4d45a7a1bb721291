//! Resampling motion to another frame rate: slerp for rotations, linear interpolation for
//! translations (not frame repetition).

use crate::bvh::{Bvh, BvhError};
use crate::pose::LocalPose;

/// Number of frames at `dt_out_s` that fit in the span of `frames` frames at `dt_in_s`, first and last
/// frame times included: `floor((frames−1)·dt_in/dt_out + 0.01) + 1`, 0 for 0. The 0.01 frame of slack
/// absorbs frame times written with few digits (`0.0333333` for 1/30 s); an output frame up to 1% of a
/// frame past the last input frame holds that frame.
pub fn resampled_frames(frames: usize, dt_in_s: f64, dt_out_s: f64) -> usize {
    if frames == 0 {
        return 0;
    }
    let span = (frames - 1) as f64 * dt_in_s / dt_out_s;
    (span + 0.01).floor() as usize + 1
}

/// Resamples `pose`, sampled every `dt_in_s` seconds, at `dt_out_s`: output frame k is at time
/// `k·dt_out_s`, interpolated between the two input frames around it (shortest-path slerp of the
/// normalised rotations, lerp of the translations). Both steps must be positive and finite; frame 0 is
/// kept exactly.
pub fn resample_pose(pose: &LocalPose, dt_in_s: f64, dt_out_s: f64) -> LocalPose {
    let frames = resampled_frames(pose.frames, dt_in_s, dt_out_s);
    let j = pose.joints;
    let mut rot = Vec::with_capacity(frames * j);
    let mut pos = Vec::with_capacity(frames * j);
    for k in 0..frames {
        let u = k as f64 * dt_out_s / dt_in_s;
        let i = (u.floor() as usize).min(pose.frames.saturating_sub(2));
        let t = (u - i as f64).clamp(0.0, 1.0);
        let next = (i + 1).min(pose.frames - 1);
        for joint in 0..j {
            let (a, b) = (pose.index(i, joint), pose.index(next, joint));
            rot.push(pose.rot[a].normalize().slerp(pose.rot[b].normalize(), t));
            pos.push(pose.pos[a].lerp(pose.pos[b], t));
        }
    }
    LocalPose { joints: j, frames, rot, pos }
}

impl Bvh {
    /// This motion at `fps` frames per second: local poses resampled with [`resample_pose`], written back
    /// in each joint's channel order ([`Bvh::from_local_pose`]). The output covers the same time span.
    pub fn resample(&self, fps: f64) -> Result<Bvh, BvhError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(BvhError::Invalid(format!("target frame rate {fps} fps is not positive")));
        }
        let dt_out_s = 1.0 / fps;
        let pose = resample_pose(&self.local_pose(), self.frame_time_s, dt_out_s);
        Bvh::from_local_pose(&self.skeleton, &pose, dt_out_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    fn track(angles_rad: &[f64], xs: &[f64]) -> LocalPose {
        LocalPose {
            joints: 1,
            frames: angles_rad.len(),
            rot: angles_rad.iter().map(|&a| DQuat::from_rotation_y(a)).collect(),
            pos: xs.iter().map(|&x| DVec3::new(x, 0.0, 0.0)).collect(),
        }
    }

    #[test]
    fn frame_counts_cover_the_same_span() {
        assert_eq!(resampled_frames(0, 1.0 / 60.0, 1.0 / 30.0), 0);
        assert_eq!(resampled_frames(1, 1.0 / 60.0, 1.0 / 30.0), 1);
        assert_eq!(resampled_frames(61, 1.0 / 60.0, 1.0 / 30.0), 31);
        assert_eq!(resampled_frames(21, 1.0 / 20.0, 1.0 / 60.0), 61);
        assert_eq!(resampled_frames(2752, 0.0083333, 1.0 / 30.0), 688);
        assert_eq!(resampled_frames(10, 0.1, 0.3), 4);
    }

    #[test]
    fn upsampling_interpolates_rotations_and_positions() {
        let pose = track(&[0.0, 0.6], &[0.0, 3.0]);
        let out = resample_pose(&pose, 1.0, 1.0 / 3.0);
        assert_eq!(out.frames, 4);
        for (k, want) in [0.0, 0.2, 0.4, 0.6].into_iter().enumerate() {
            assert!(out.rot[k].angle_between(DQuat::from_rotation_y(want)) < 1e-12, "frame {k}");
            assert!((out.pos[k].x - want * 5.0).abs() < 1e-12);
        }
    }

    #[test]
    fn slerp_takes_the_short_way_across_the_sign_flip() {
        let mut pose = track(&[3.0, 3.4], &[0.0, 0.0]);
        pose.rot[1] = -pose.rot[1];
        let out = resample_pose(&pose, 1.0, 0.5);
        assert!(out.rot[1].angle_between(DQuat::from_rotation_y(3.2)) < 1e-12);
    }

    #[test]
    fn downsampling_keeps_every_other_frame_exactly() {
        let angles: Vec<f64> = (0..9).map(|i| 0.1 * i as f64).collect();
        let xs: Vec<f64> = (0..9).map(|i| i as f64).collect();
        let out = resample_pose(&track(&angles, &xs), 1.0 / 60.0, 1.0 / 30.0);
        assert_eq!(out.frames, 5);
        for k in 0..5 {
            assert!(out.rot[k].angle_between(DQuat::from_rotation_y(angles[2 * k])) < 1e-12);
            assert!((out.pos[k].x - xs[2 * k]).abs() < 1e-12);
        }
    }
}
