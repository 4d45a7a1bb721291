//! Beat consistency (BC, EMAGE's `BC` class; EVALUATION.md §1.3, golden MANIFEST-2.md §5).
//!
//! Motion beats are strict local minima of normalised joint speed; the score averages, over **audio
//! onsets**, a Gaussian of the distance to the nearest motion beat (σ = 0.3 s), per joint, then over the
//! 13 upper-body joints. Joints without beats score 0. Higher is better; EMAGE tables print ×10.
//!
//! Differences from EMAGE, by choice: the speed threshold is applied at the beat's own frame (EMAGE
//! indexes its full-sequence mask with crop-relative indices, shifting it by the crop's start; golden
//! `crop_quirk`), and the per-joint mean speed may be taken from the clip itself when no training-set mean
//! is given (EMAGE uses `mean_vel_smplxflame_30.npy`).

use crate::positions::Positions;
use crate::{Error, Result};
use std::ops::Range;

/// The ZeroEGGS joints standing in for EMAGE's SMPL-X upper body `[3,6,9,12,13,14,15,16,17,18,19,20,21]`
/// (spine1–3, neck, head, collars, shoulders, elbows, wrists). ZeroEGGS `Spine` and `Neck1` are dropped;
/// `Spine3`, like SMPL-X spine3, is the parent of the neck and both collars. ZeroEGGS indices
/// [2,3,4,5,7,9,10,11,12,35,36,37,38].
pub const ZEGGS_UPPER_BODY: [&str; 13] = [
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

/// EMAGE's parameters: σ = 0.3 s, minima over 7 frames each side, normalised-speed threshold 0.1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeatParams {
    /// Width of the Gaussian, in seconds.
    pub sigma_s: f64,
    /// A beat is smaller than this many neighbours on each side.
    pub order: usize,
    /// A beat's normalised speed must exceed this (speed / mean speed, unitless).
    pub threshold: f64,
}

impl Default for BeatParams {
    fn default() -> Self {
        Self { sigma_s: 0.3, order: 7, threshold: 0.1 }
    }
}

/// Per-joint speed, frames × joints, in length units per second: central differences inside, one-sided
/// at the first and last frame (`v₀ = (x₁ − x₀)·fps`, `v_t = (x_{t+1} − x_{t−1})·fps/2`).
pub fn joint_speeds(p: &Positions) -> Result<Vec<f64>> {
    if p.frames < 2 {
        return Err(Error::input("joint speed", format!("needs at least 2 frames, got {}", p.frames)));
    }
    let last = p.frames - 1;
    let mut speed = Vec::with_capacity(p.frames * p.joints);
    for t in 0..p.frames {
        let (a, b, scale) = match t {
            0 => (1, 0, p.fps),
            t if t == last => (last, last - 1, p.fps),
            t => (t + 1, t - 1, p.fps / 2.0),
        };
        for j in 0..p.joints {
            let (x1, x0) = (p.at(a, j), p.at(b, j));
            let v = [(x1[0] - x0[0]) * scale, (x1[1] - x0[1]) * scale, (x1[2] - x0[2]) * scale];
            speed.push((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        }
    }
    Ok(speed)
}

/// Mean over frames of each joint's speed (`speed` is frames × joints).
pub fn mean_speeds(speed: &[f64], joints: usize) -> Vec<f64> {
    let frames = speed.len() / joints.max(1);
    (0..joints).map(|j| (0..frames).map(|t| speed[t * joints + j]).sum::<f64>() / frames as f64).collect()
}

/// Motion beats per joint: frame indices relative to `range.start` where the normalised speed
/// `speed / mean_speed` is a strict minimum against `order` neighbours on each side within `range`
/// (`scipy.signal.argrelextrema(.., np.less, order, mode='clip')`: the range's end frames never count)
/// and exceeds `threshold` at that frame.
pub fn motion_beats(
    speed: &[f64],
    mean_speed: &[f64],
    range: Range<usize>,
    params: &BeatParams,
) -> Result<Vec<Vec<usize>>> {
    let joints = mean_speed.len();
    let frames = speed.len().checked_div(joints).unwrap_or(0);
    if joints == 0 || speed.len() != frames * joints || range.end > frames || range.start >= range.end {
        return Err(Error::input(
            "motion beats",
            format!("range {range:?} with {} speeds for {joints} joints", speed.len()),
        ));
    }
    if let Some(j) = mean_speed.iter().position(|m| !m.is_finite() || *m <= 0.0) {
        return Err(Error::input(
            "motion beats",
            format!("mean speed of joint {j} is {}, not > 0", mean_speed[j]),
        ));
    }
    let n = range.end - range.start;
    let beats = (0..joints)
        .map(|j| {
            let s = |i: usize| speed[(range.start + i) * joints + j] / mean_speed[j];
            (0..n)
                .filter(|&i| {
                    let x = s(i);
                    (1..=params.order).all(|k| x < s((i + k).min(n - 1)) && x < s(i.saturating_sub(k)))
                        && x > params.threshold
                })
                .collect()
        })
        .collect();
    Ok(beats)
}

/// EMAGE's `GAHR(motion_beats_s, onsets_s, σ)`: `(1/|A|) Σ_{a∈A} exp(−min_m (a − m)² / (2σ²))`, averaged over
/// the audio onsets `A`; 0 when there are no motion beats. `None` when there are no onsets.
pub fn gahr(motion_beats_s: &[f64], onsets_s: &[f64], sigma_s: f64) -> Option<f64> {
    if onsets_s.is_empty() {
        return None;
    }
    if motion_beats_s.is_empty() {
        return Some(0.0);
    }
    let mut total = 0.0;
    for a in onsets_s {
        let nearest = motion_beats_s.iter().fold(f64::INFINITY, |m, b| m.min((b - a).abs()));
        total += (-(nearest * nearest) / (2.0 * sigma_s * sigma_s)).exp();
    }
    Some(total / onsets_s.len() as f64)
}

/// The beat-consistency score of one take.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BeatConsistency {
    /// Mean of `per_joint` (EMAGE prints ×10).
    pub score: f64,
    /// `BC_j` per joint, in the order of the positions given.
    pub per_joint: Vec<f64>,
    /// Motion beats per joint, in frames relative to the range start.
    pub beats: Vec<Vec<usize>>,
    /// Audio onsets used, seconds relative to the range start.
    pub onsets_s: Vec<f64>,
}

/// BC of `positions` (the 13 upper-body joints, e.g. [`ZEGGS_UPPER_BODY`]) against audio onsets.
///
/// `frames` is the evaluated frame range; `onsets_s` are onset times in seconds relative to its start
/// (detected on the matching audio span). `mean_speed` is per joint (length units/s); `None` takes it
/// from the whole take.
pub fn beat_consistency(
    positions: &Positions,
    frames: Range<usize>,
    onsets_s: &[f64],
    mean_speed: Option<&[f64]>,
    params: &BeatParams,
) -> Result<BeatConsistency> {
    let speed = joint_speeds(positions)?;
    let own_mean;
    let mean_speed = match mean_speed {
        Some(m) if m.len() == positions.joints => m,
        Some(m) => {
            return Err(Error::input(
                "beat consistency",
                format!("{} mean speeds given for {} joints", m.len(), positions.joints),
            ))
        }
        None => {
            own_mean = mean_speeds(&speed, positions.joints);
            &own_mean
        }
    };
    let beats = motion_beats(&speed, mean_speed, frames, params)?;
    let per_joint = beats
        .iter()
        .map(|b| {
            let times: Vec<f64> = b.iter().map(|&f| f as f64 / positions.fps).collect();
            gahr(&times, onsets_s, params.sigma_s)
                .ok_or_else(|| Error::input("beat consistency", "the audio has no onsets"))
        })
        .collect::<Result<Vec<f64>>>()?;
    let score = per_joint.iter().sum::<f64>() / per_joint.len() as f64;
    Ok(BeatConsistency { score, per_joint, beats, onsets_s: onsets_s.to_vec() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strict_minima_with_clip_edges() {
        // One joint, order 2: minima at 3 (strict) but not at 0 (edge) nor 6/7 (tie).
        let speed = [0.5, 2.0, 3.0, 1.0, 3.0, 4.0, 2.0, 2.0, 5.0, 6.0];
        let p = BeatParams { sigma_s: 0.3, order: 2, threshold: 0.0 };
        assert_eq!(motion_beats(&speed, &[1.0], 0..10, &p).unwrap(), vec![vec![3]]);
        // The threshold drops a minimum whose normalised speed is too small.
        let p = BeatParams { threshold: 1.5, ..p };
        assert_eq!(motion_beats(&speed, &[1.0], 0..10, &p).unwrap(), vec![Vec::<usize>::new()]);
        // Relative to a range start.
        let p = BeatParams { threshold: 0.0, ..p };
        assert_eq!(motion_beats(&speed, &[1.0], 1..9, &p).unwrap(), vec![vec![2]]);
    }

    #[test]
    fn gahr_values() {
        assert_eq!(gahr(&[1.0], &[1.0, 1.0], 0.3), Some(1.0));
        let g = gahr(&[0.0], &[0.3], 0.3).unwrap();
        assert!((g - (-0.5f64).exp()).abs() < 1e-15);
        assert_eq!(gahr(&[], &[0.3], 0.3), Some(0.0));
        assert_eq!(gahr(&[0.1], &[], 0.3), None);
    }

    #[test]
    fn speeds_use_central_differences() {
        // x = t² along one axis at 10 fps: central difference is exact for the derivative 2t·fps².
        let xyz: Vec<f64> = (0..4).flat_map(|t| [(t * t) as f64, 0.0, 0.0]).collect();
        let p = Positions::new(4, 1, 10.0, xyz).unwrap();
        let s = joint_speeds(&p).unwrap();
        assert_eq!(s, vec![10.0, 20.0, 40.0, 50.0]);
        assert_eq!(mean_speeds(&s, 1), vec![30.0]);
    }

    #[test]
    fn motionless_joint_is_an_error_not_nan() {
        let p = Positions::new(20, 1, 30.0, vec![1.0; 60]).unwrap();
        assert!(beat_consistency(&p, 0..20, &[0.1], None, &BeatParams::default()).is_err());
    }
}
