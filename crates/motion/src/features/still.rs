//! The nearest still pose to a feature frame, used to seed generation with the mean pose.

use super::layout::{DIMS, LTXY, LVEL, LVRT, ROOT_ROT, ROOT_VEL, ROOT_VRT};
use super::zquat::orthogonalize_from_xy;
use glam::DVec3;

/// `frame` (1141 raw, denormalised values) as a valid pose at rest: each joint's 6-d rotation replaced
/// by the first two columns of its orthonormalised matrix, the root rotation normalised, every velocity
/// zero; positions and gaze kept. The per-dimension mean of a dataset is not a pose (its rotation
/// columns are shorter than 1), which is what the peers seed with (PEERS.md §G.8).
pub fn still_pose(frame: &[f64]) -> Vec<f64> {
    assert_eq!(frame.len(), DIMS, "one frame of {DIMS} features");
    let mut out = frame.to_vec();
    let q = &mut out[ROOT_ROT];
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 1e-12 {
        q.iter_mut().for_each(|v| *v /= norm);
    } else {
        q.copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
    }
    for six in out[LTXY].chunks_exact_mut(6) {
        let m = orthogonalize_from_xy(DVec3::new(six[0], six[1], six[2]), DVec3::new(six[3], six[4], six[5]));
        six.copy_from_slice(&[m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1]]);
    }
    for range in [ROOT_VEL, ROOT_VRT, LVEL, LVRT] {
        out[range].fill(0.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotations_become_orthonormal_and_velocities_zero() {
        let mut frame: Vec<f64> = (0..DIMS).map(|i| (i as f64 * 0.37).sin()).collect();
        frame[ROOT_ROT].copy_from_slice(&[0.5, 0.0, 0.5, 0.0]);
        let still = still_pose(&frame);
        let q = &still[ROOT_ROT];
        assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
        for six in still[LTXY].chunks_exact(6) {
            let (c0, c1) = (DVec3::new(six[0], six[1], six[2]), DVec3::new(six[3], six[4], six[5]));
            assert!((c0.length() - 1.0).abs() < 1e-9 && (c1.length() - 1.0).abs() < 1e-9);
            assert!(c0.dot(c1).abs() < 1e-9);
        }
        assert!(still[LVEL].iter().chain(&still[ROOT_VEL]).all(|&v| v == 0.0));
        assert_eq!(still[..3], frame[..3], "root position kept");
    }
}
