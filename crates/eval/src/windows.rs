//! Motion windows for the Fréchet distance (EVALUATION.md §1.2, GENEA raw-space FGD).
//!
//! A take's joint positions are z-normalised per coordinate with statistics of the reference set (GENEA
//! normalises every frame with the natural-motion mean and std), then cut into windows of `frames` frames
//! every `stride` frames; each window, flattened frame-major (frames × joints × 3), is one sample.

use crate::positions::Positions;
use crate::{Error, Result};

/// Window length and hop, in frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WindowSpec {
    pub frames: usize,
    pub stride: usize,
}

impl WindowSpec {
    /// GENEA's 30-frame windows with half-window stride (1 s at 30 fps).
    pub const GENEA_30: WindowSpec = WindowSpec { frames: 30, stride: 15 };

    /// Number of windows in a take of `frames` frames (0 if it is shorter than one window).
    pub fn count(&self, frames: usize) -> usize {
        if frames < self.frames || self.stride == 0 {
            0
        } else {
            (frames - self.frames) / self.stride + 1
        }
    }
}

/// Per-coordinate mean and standard deviation (joints × 3 values each).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Normaliser {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
}

/// Standard deviations below this are treated as 1 (a motionless coordinate stays centred, not blown up).
const MIN_STD: f64 = 1e-8;

impl Normaliser {
    /// Fits the statistics over every frame of `takes` (all with the same joint count).
    pub fn fit(takes: &[&Positions]) -> Result<Self> {
        let width = takes.first().map(|p| p.joints * 3).unwrap_or(0);
        let frames: usize = takes.iter().map(|p| p.frames).sum();
        if width == 0 || frames < 2 || takes.iter().any(|p| p.joints * 3 != width) {
            return Err(Error::input("normaliser", "needs at least 2 frames of takes with one joint count"));
        }
        let mut mean = vec![0.0; width];
        for p in takes {
            for t in 0..p.frames {
                mean.iter_mut().zip(p.frame(t)).for_each(|(m, x)| *m += x);
            }
        }
        mean.iter_mut().for_each(|m| *m /= frames as f64);
        let mut var = vec![0.0; width];
        for p in takes {
            for t in 0..p.frames {
                var.iter_mut().zip(p.frame(t)).zip(&mean).for_each(|((v, x), m)| *v += (x - m) * (x - m));
            }
        }
        let std = var
            .iter()
            .map(|v| (v / frames as f64).sqrt())
            .map(|s| if s < MIN_STD { 1.0 } else { s })
            .collect();
        Ok(Self { mean, std })
    }

    /// Normalised windows of one take, `count × (frames · joints · 3)` row-major.
    pub fn windows(&self, p: &Positions, spec: WindowSpec) -> Result<Vec<f64>> {
        let width = p.joints * 3;
        if width != self.mean.len() {
            return Err(Error::input(
                "windows",
                format!("take has {} joints, the normaliser {}", p.joints, self.mean.len() / 3),
            ));
        }
        let count = spec.count(p.frames);
        let mut out = Vec::with_capacity(count * spec.frames * width);
        for w in 0..count {
            for t in w * spec.stride..w * spec.stride + spec.frames {
                let frame = p.frame(t).iter().zip(&self.mean).zip(&self.std).map(|((x, m), s)| (x - m) / s);
                out.extend(frame);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_count_and_layout() {
        let spec = WindowSpec { frames: 3, stride: 2 };
        assert_eq!(spec.count(2), 0);
        assert_eq!(spec.count(3), 1);
        assert_eq!(spec.count(8), 3);
        let xyz: Vec<f64> = (0..6).flat_map(|t| [t as f64, 0.0, 5.0]).collect();
        let p = Positions::new(6, 1, 30.0, xyz).unwrap();
        let n = Normaliser::fit(&[&p]).unwrap();
        assert_eq!(n.mean, vec![2.5, 0.0, 5.0]);
        assert_eq!(n.std[1], 1.0); // motionless coordinate
        let w = n.windows(&p, spec).unwrap();
        assert_eq!(w.len(), 2 * 3 * 3);
        // Second window starts at frame 2: x = (2 − 2.5)/std.
        assert!((w[9] - (2.0 - 2.5) / n.std[0]).abs() < 1e-15);
    }
}
