//! BVH motion → 1141-d frames, as DSG `process_zeggs_bvh.py::preprocess_animation` computes them.
//!
//! Everything is computed in f64 (the peers mix f32 rotations with f64 vector maths; MANIFEST §4 gives
//! the resulting differences, all well inside the tolerances). Frames are returned in f64; files hold f32.

use super::layout::{DIMS, GAZE_DIR, LPOS, LTXY, LVEL, LVRT, ROOT_POS, ROOT_ROT, ROOT_VEL, ROOT_VRT};
use super::zquat::{between, helical, positive_w};
use super::{check_fps, FeatureError};
use crate::resample::resample_pose;
use crate::zeggs::{match_joints, HEAD, HIPS, JOINT_COUNT as J, PARENTS, SPINE2};
use crate::{Bvh, LocalPose};
use glam::{DQuat, DVec3};

/// Distance of the assumed listener in front of the speaker, cm (`gaze_distance`).
const GAZE_DISTANCE_CM: f64 = 100.0;

/// The frame rate to compute features at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameRate {
    /// The file's own frames, velocities over its frame time.
    Native,
    /// This many frames per second. A whole fraction of the file's rate takes every k-th frame, as DSG
    /// does for 60 → 20 fps (`[0::3]`, velocities over `1/fps`), so the peers' statistics stay valid;
    /// any other rate resamples (slerp, with a warning).
    Fps(f64),
}

/// Features of a motion: `frames × DIMS` values (row-major, f64) sampled at `fps`.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoded {
    pub frames: usize,
    pub fps: f64,
    pub values: Vec<f64>,
}

/// The features of a BVH on the ZeroEGGS skeleton (any joint order, 3 or 6 channels per joint; joints
/// are matched by name and the hierarchy must be the ZeroEGGS one).
pub fn encode_bvh(bvh: &Bvh, rate: FrameRate) -> Result<Encoded, FeatureError> {
    let dt_file_s = bvh.frame_time_s;
    if !(dt_file_s.is_finite() && dt_file_s > 0.0) {
        return Err(FeatureError::FrameTime(dt_file_s));
    }
    let names: Vec<&str> = bvh.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    let map = match_joints(&names, &bvh.skeleton.parents())?;
    let pose = reorder(&bvh.local_pose(), &map);
    let (pose, dt_s) = match rate {
        FrameRate::Native => (pose, dt_file_s),
        FrameRate::Fps(fps) => at_rate(pose, dt_file_s, check_fps(fps)?),
    };
    let values = encode_pose(&pose, dt_s)?;
    Ok(Encoded { frames: pose.frames, fps: 1.0 / dt_s, values })
}

/// The pose with joints in ZeroEGGS order: joint `z` of the result is joint `map[z]` of `pose`.
fn reorder(pose: &LocalPose, map: &[usize]) -> LocalPose {
    let pick = |t: usize, z: usize| pose.index(t, map[z]);
    let indices: Vec<usize> =
        (0..pose.frames).flat_map(|t| (0..map.len()).map(move |z| pick(t, z))).collect();
    LocalPose {
        joints: map.len(),
        frames: pose.frames,
        rot: indices.iter().map(|&i| pose.rot[i]).collect(),
        pos: indices.iter().map(|&i| pose.pos[i]).collect(),
    }
}

/// `pose` (one frame every `dt_file_s`) at `fps`, and the frame time the velocities use.
fn at_rate(pose: LocalPose, dt_file_s: f64, fps: f64) -> (LocalPose, f64) {
    let ratio = 1.0 / (fps * dt_file_s);
    let stride = ratio.round();
    if stride >= 1.0 && (ratio - stride).abs() <= 1e-3 * ratio {
        if stride == 1.0 {
            return (pose, dt_file_s);
        }
        tracing::info!("{:.3} fps → {fps} fps: taking every {stride}th frame, as DSG does", 1.0 / dt_file_s);
        let stride = stride as usize;
        let frames = pose.frames.div_ceil(stride);
        let (rot, pos) = (
            every_nth_frame(&pose.rot, pose.joints, stride),
            every_nth_frame(&pose.pos, pose.joints, stride),
        );
        return (LocalPose { joints: pose.joints, frames, rot, pos }, 1.0 / fps);
    }
    tracing::warn!(
        "{:.3} fps is not a whole multiple of {fps} fps: resampling (slerp), unlike DSG's decimation",
        1.0 / dt_file_s
    );
    (resample_pose(&pose, dt_file_s, 1.0 / fps), 1.0 / fps)
}

/// Frames 0, `stride`, 2·`stride`, … of a frame-major array of `joints` values a frame.
fn every_nth_frame<T: Copy>(values: &[T], joints: usize, stride: usize) -> Vec<T> {
    values.chunks(joints).step_by(stride).flatten().copied().collect()
}

/// The 1141-d frames (row-major, `frames × DIMS`, f64) of a local pose on the ZeroEGGS skeleton
/// (joints in [`crate::zeggs`] order, positions in cm) sampled every `dt_s` seconds.
///
/// Velocities of frame 0 are extrapolated as the peers do, `v[0] = v[1] − (v[3] − v[2])`; with fewer than
/// four frames the extrapolation uses what exists (`2 v[1] − v[2]`, `v[1]`, or zero for a single frame).
pub fn encode_pose(pose: &LocalPose, dt_s: f64) -> Result<Vec<f64>, FeatureError> {
    if pose.joints != J {
        return Err(FeatureError::Joints(pose.joints));
    }
    if pose.frames == 0 {
        return Err(FeatureError::NoFrames);
    }
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(FeatureError::FrameTime(dt_s));
    }
    let frames = pose.frames;
    let (grot, gpos) = crate::fk(&PARENTS, pose);
    let root_pos: Vec<DVec3> =
        (0..frames).map(|t| gpos[t * J + SPINE2] * DVec3::new(1.0, 0.0, 1.0)).collect();
    let root_rot: Vec<DQuat> =
        (0..frames).map(|t| yaw_towards(ground_direction(grot[t * J + HIPS]))).collect();
    let gaze_pos = median_point(
        (0..frames).map(|t| root_pos[t] + GAZE_DISTANCE_CM * ground_direction(grot[t * J + HEAD])).collect(),
    );

    // Make the root relative to the ground-projected, yaw-only root frame.
    let mut lrot = pose.rot.clone();
    let mut lpos = pose.pos.clone();
    for t in 0..frames {
        let inv = root_rot[t].conjugate();
        lrot[t * J] = inv * lrot[t * J];
        lpos[t * J] = inv * (lpos[t * J] - root_pos[t]);
    }

    let lvel = velocities(frames, J, |t, j| (lpos[t * J + j] - lpos[(t - 1) * J + j]) / dt_s);
    let lvrt = velocities(frames, J, |t, j| angular_velocity(lrot[t * J + j], lrot[(t - 1) * J + j], dt_s));
    let root_vel = in_previous_root_frame(
        velocities(frames, 1, |t, _| (root_pos[t] - root_pos[t - 1]) / dt_s),
        &root_rot,
    );
    let root_vrt = in_previous_root_frame(
        velocities(frames, 1, |t, _| angular_velocity(root_rot[t], root_rot[t - 1], dt_s)),
        &root_rot,
    );

    let mut out = vec![0.0f64; frames * DIMS];
    for (t, row) in out.chunks_exact_mut(DIMS).enumerate() {
        put(&mut row[ROOT_POS], &[root_pos[t]]);
        let q = root_rot[t];
        row[ROOT_ROT].copy_from_slice(&[q.w, q.x, q.y, q.z]);
        put(&mut row[ROOT_VEL], &[root_vel[t]]);
        put(&mut row[ROOT_VRT], &[root_vrt[t]]);
        put(&mut row[LPOS], &lpos[t * J..(t + 1) * J]);
        let axes: Vec<DVec3> =
            lrot[t * J..(t + 1) * J].iter().flat_map(|&r| [r * DVec3::X, r * DVec3::Y]).collect();
        put(&mut row[LTXY], &axes);
        put(&mut row[LVEL], &lvel[t * J..(t + 1) * J]);
        put(&mut row[LVRT], &lvrt[t * J..(t + 1) * J]);
        put(&mut row[GAZE_DIR], &[root_rot[t].conjugate() * (gaze_pos - root_pos[t])]);
    }
    Ok(out)
}

/// The joint's forward axis (local +z) projected on the ground and normalised (+z if it points straight
/// up or down, where the peers would produce NaN).
fn ground_direction(global_rot: DQuat) -> DVec3 {
    let mut fwd = global_rot * DVec3::Z;
    fwd.y = 0.0;
    fwd.try_normalize().unwrap_or(DVec3::Z)
}

/// `normalize(between(+z, fwd))`: the yaw turning +z to the ground direction `fwd` (a half turn about +y
/// for `fwd = −z`, where `between` degenerates to zero).
fn yaw_towards(fwd: DVec3) -> DQuat {
    let q = between(DVec3::Z, fwd);
    if q.length_squared() > 1e-24 {
        q.normalize()
    } else {
        DQuat::from_rotation_y(std::f64::consts::PI)
    }
}

/// Per-component median (numpy's: the mean of the two middle values for an even count).
fn median_point(points: Vec<DVec3>) -> DVec3 {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    DVec3::new(
        median(points.iter().map(|p| p.x).collect()),
        median(points.iter().map(|p| p.y).collect()),
        median(points.iter().map(|p| p.z).collect()),
    )
}

/// Scaled-axis angular velocity from `previous` to `current`, rad/s: `2 log(|q_t q_{t−1}⁻¹|) / dt`.
fn angular_velocity(current: DQuat, previous: DQuat, dt_s: f64) -> DVec3 {
    helical(positive_w(current * previous.conjugate())) / dt_s
}

/// `frames × n` velocities from `at(t, i)` for t ≥ 1, with the peers' first-frame extrapolation.
fn velocities(frames: usize, n: usize, at: impl Fn(usize, usize) -> DVec3) -> Vec<DVec3> {
    let mut v = vec![DVec3::ZERO; frames * n];
    for t in 1..frames {
        for i in 0..n {
            v[t * n + i] = at(t, i);
        }
    }
    for i in 0..n {
        let f = |t: usize| v[t * n + i];
        v[i] = match frames {
            0 | 1 => DVec3::ZERO,
            2 => f(1),
            3 => f(1) - (f(2) - f(1)),
            _ => f(1) - (f(3) - f(2)),
        };
    }
    v
}

/// Rotates root velocities of frame t ≥ 1 into the root frame of t − 1, and frame 0 into its own.
fn in_previous_root_frame(mut v: Vec<DVec3>, root_rot: &[DQuat]) -> Vec<DVec3> {
    for t in (0..v.len()).rev() {
        v[t] = root_rot[t.saturating_sub(1)].conjugate() * v[t];
    }
    v
}

fn put(dst: &mut [f64], vectors: &[DVec3]) {
    for (d, v) in dst.chunks_exact_mut(3).zip(vectors) {
        d.copy_from_slice(&v.to_array());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::layout::BLOCKS;
    use crate::ReadOptions;
    use fileio::Npz;

    const TAKE: &str = "zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh";

    /// MANIFEST §4 tolerances: velocities 5e-4, positions and gaze 5e-5, rotations 5e-6.
    fn tolerance(block: &str) -> f64 {
        match block {
            "root_vel" | "root_vrt" | "lvel" | "lvrt" => 5e-4,
            "root_rot" | "ltxy" => 5e-6,
            _ => 5e-5,
        }
    }

    /// Max |ours − golden| per block, failing past the block's tolerance. `scale` multiplies the
    /// golden velocities.
    fn assert_blocks(ours: &[f64], golden: &[f64], velocity_scale: f64) {
        assert_eq!(ours.len(), golden.len());
        for (name, range) in BLOCKS {
            let scale = if tolerance(name) == 5e-4 { velocity_scale } else { 1.0 };
            let worst = ours
                .chunks_exact(DIMS)
                .zip(golden.chunks_exact(DIMS))
                .flat_map(|(a, b)| {
                    a[range.clone()].iter().zip(&b[range.clone()]).map(|(x, y)| (x - y * scale).abs())
                })
                .fold(0.0, f64::max);
            eprintln!("{name}: max |diff| {worst:.2e}");
            assert!(worst <= tolerance(name), "{name}: max |diff| {worst:e} > {:e}", tolerance(name));
        }
    }

    fn read(path: &std::path::Path) -> Bvh {
        Bvh::read(path, ReadOptions::default()).unwrap()
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn native_rate_matches_dsg_on_the_real_take() {
        let Some(path) = fileio::fixture(TAKE) else { return };
        let golden = Npz::open(&fileio::fixture("golden/zeggs_features_067.npz").unwrap())
            .unwrap()
            .array::<f64>("features_fps60_passthrough")
            .unwrap();
        let encoded = encode_bvh(&read(&path), FrameRate::Native).unwrap();
        assert_eq!((encoded.frames, golden.shape.clone()), (2065, vec![2065, DIMS]));
        assert!((encoded.fps - 30.0).abs() < 1e-9);
        let as_stored: Vec<f64> = encoded.values.iter().map(|&x| x as f32 as f64).collect();
        assert_blocks(&as_stored, &golden.data, 1.0);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn whole_fractions_decimate_like_dsg() {
        // DSG's features_fps20 took every third frame of this 30 fps file with dt = 0.05; asking for
        // 10 fps takes the same frames with dt = 0.1, so velocities are exactly half of theirs.
        let Some(path) = fileio::fixture(TAKE) else { return };
        let golden = Npz::open(&fileio::fixture("golden/zeggs_features_067.npz").unwrap())
            .unwrap()
            .array::<f64>("features_fps20")
            .unwrap();
        let encoded = encode_bvh(&read(&path), FrameRate::Fps(10.0)).unwrap();
        assert_eq!(encoded.frames, 689);
        assert_blocks(&encoded.values, &golden.data, 0.5);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn other_rates_resample_and_six_channel_joints_work() {
        let Some(path) = fileio::fixture(TAKE) else { return };
        let encoded = encode_bvh(&read(&path), FrameRate::Fps(20.0)).unwrap();
        assert_eq!(encoded.frames, 1377, "2065 frames at 30 fps span 68.8 s = 1377 frames at 20 fps");
        assert_eq!(encoded.fps, 20.0);
        assert!(encoded.values.iter().all(|x| x.is_finite()));

        let geno =
            encode_bvh(&read(&fileio::fixture("zeggs/Geno_bind.bvh").unwrap()), FrameRate::Native).unwrap();
        assert_eq!(geno.frames, 2);
        assert!(geno.values.iter().all(|x| x.is_finite()));
        // Two identical frames: no motion, and the root frame puts the character facing +z.
        assert!(geno.values[LVEL.start..LVRT.end].iter().all(|v| v.abs() < 1e-9));
        assert_eq!(geno.values[..DIMS], geno.values[DIMS..]);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn other_skeletons_are_rejected_with_the_joint_lists() {
        let Some(path) = fileio::fixture("bvh/cmu_01_01_assimp.bvh") else { return };
        let err = encode_bvh(&read(&path), FrameRate::Native).unwrap_err().to_string();
        assert!(
            err.contains("missing joints [") && err.contains("Spine2") && err.contains("LeftHandThumb1"),
            "{err}"
        );
        assert!(err.contains("unexpected joints [") && err.contains("LowerBack"), "{err}");
    }

    #[test]
    fn short_and_degenerate_poses_do_not_panic() {
        let one =
            LocalPose { joints: J, frames: 1, rot: vec![DQuat::IDENTITY; J], pos: vec![DVec3::ZERO; J] };
        let frame = encode_pose(&one, 1.0 / 60.0).unwrap();
        assert!(frame.iter().all(|x| x.is_finite()));
        assert!(frame[ROOT_VEL.start..ROOT_VRT.end].iter().all(|&v| v == 0.0));
        assert!(matches!(encode_pose(&one, 0.0), Err(FeatureError::FrameTime(_))));
        let empty = LocalPose { frames: 0, rot: vec![], pos: vec![], ..one.clone() };
        assert!(matches!(encode_pose(&empty, 0.1), Err(FeatureError::NoFrames)));
        // Hips turned to face −z: the yaw is a half turn, not NaN.
        let mut back = one.clone();
        back.rot[HIPS] = DQuat::from_rotation_y(std::f64::consts::PI);
        let frame = encode_pose(&back, 0.1).unwrap();
        assert!((frame[ROOT_ROT.start + 2].abs() - 1.0).abs() < 1e-12, "{:?}", &frame[ROOT_ROT]);
    }
}
