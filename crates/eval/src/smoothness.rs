//! Average jerk and acceleration (GENEA `calk_jerk_or_acceleration.py`; EVALUATION.md §1.5).
//!
//! For one take: the n-th finite difference of each coordinate over frames (`np.diff(X, n, axis=0)`), the L2
//! norm per joint per frame, the mean over frames, times `fps^n`, then the mean over joints. Units: length
//! units / s² (n = 2, acceleration) or / s³ (n = 3, jerk). Over a set of takes, mean ± std of the per-take
//! values (numpy's default std, ddof 0).

use crate::positions::Positions;
use crate::{Error, Result};

/// Mean magnitude of the `order`-th time derivative of joint position (2: acceleration, 3: jerk).
pub fn average_derivative(p: &Positions, order: usize) -> Result<f64> {
    if order == 0 || p.frames <= order || p.joints == 0 {
        return Err(Error::input(
            "jerk/acceleration",
            format!(
                "a difference of order {order} needs more than {order} frames and a joint, got {} frames",
                p.frames
            ),
        ));
    }
    let width = p.joints * 3;
    let mut diff = p.xyz.clone();
    for n in 0..order {
        let rows = p.frames - n - 1;
        for t in 0..rows {
            for k in 0..width {
                diff[t * width + k] = diff[(t + 1) * width + k] - diff[t * width + k];
            }
        }
    }
    let rows = p.frames - order;
    let scale = p.fps.powi(order as i32);
    let per_joint_mean = |j: usize| {
        let sum: f64 = (0..rows)
            .map(|t| {
                let d = &diff[t * width + 3 * j..t * width + 3 * j + 3];
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .sum();
        sum / rows as f64 * scale
    };
    Ok((0..p.joints).map(per_joint_mean).sum::<f64>() / p.joints as f64)
}

/// Average jerk (length units / s³).
pub fn average_jerk(p: &Positions) -> Result<f64> {
    average_derivative(p, 3)
}

/// Average acceleration (length units / s²).
pub fn average_acceleration(p: &Positions) -> Result<f64> {
    average_derivative(p, 2)
}

/// Mean and population standard deviation (ddof 0) of per-take values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

impl MeanStd {
    /// `None` for an empty slice.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        Some(Self { mean, std: var.sqrt() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_motion_has_constant_jerk() {
        // x = t³ (t in frames) at 10 fps: third difference is 6 per frame, jerk 6·10³ per second³.
        let xyz: Vec<f64> = (0..8).flat_map(|t| [0.0, (t * t * t) as f64, 0.0]).collect();
        let p = Positions::new(8, 1, 10.0, xyz).unwrap();
        assert!((average_jerk(&p).unwrap() - 6000.0).abs() < 1e-9);
        // Second difference of t³ is 6t + 6 for t = 0..=5: mean 21, ×100.
        assert!((average_acceleration(&p).unwrap() - 2100.0).abs() < 1e-9);
    }

    #[test]
    fn short_take_is_an_error() {
        let p = Positions::new(3, 1, 30.0, vec![0.0; 9]).unwrap();
        assert!(average_jerk(&p).is_err());
        assert!(average_acceleration(&p).is_ok());
    }

    #[test]
    fn mean_std() {
        let m = MeanStd::of(&[1.0, 3.0]).unwrap();
        assert_eq!((m.mean, m.std), (2.0, 1.0));
        assert!(MeanStd::of(&[]).is_none());
    }
}
