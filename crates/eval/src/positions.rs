//! Joint positions over time: the input of every motion-space metric.

use crate::{Error, Result};

/// World-space joint positions of one take, `xyz[(frame · joints + joint) · 3 + axis]` (frames × joints × 3,
/// in the BVH's length unit, cm for ZeroEGGS), sampled at `fps` frames per second.
#[derive(Debug, Clone, PartialEq)]
pub struct Positions {
    pub frames: usize,
    pub joints: usize,
    pub fps: f64,
    pub xyz: Vec<f64>,
}

impl Positions {
    /// Checks that `xyz` holds frames × joints × 3 finite values and `fps` is positive.
    pub fn new(frames: usize, joints: usize, fps: f64, xyz: Vec<f64>) -> Result<Self> {
        if xyz.len() != frames * joints * 3 {
            return Err(Error::input(
                "positions",
                format!(
                    "expected {frames} × {joints} × 3 = {} values, got {}",
                    frames * joints * 3,
                    xyz.len()
                ),
            ));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::input("positions", format!("fps must be positive, got {fps}")));
        }
        if let Some(i) = xyz.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(
                "positions",
                format!("value of frame {}, joint {} is not finite", i / (3 * joints), i / 3 % joints),
            ));
        }
        Ok(Self { frames, joints, fps, xyz })
    }

    /// The position of `joint` at `frame`.
    pub fn at(&self, frame: usize, joint: usize) -> [f64; 3] {
        let k = (frame * self.joints + joint) * 3;
        [self.xyz[k], self.xyz[k + 1], self.xyz[k + 2]]
    }

    /// One frame as a flat slice of joints × 3 values.
    pub fn frame(&self, frame: usize) -> &[f64] {
        &self.xyz[frame * self.joints * 3..(frame + 1) * self.joints * 3]
    }

    /// The take restricted to the given joints, in the order given.
    pub fn select_joints(&self, joints: &[usize]) -> Result<Self> {
        if let Some(&j) = joints.iter().find(|&&j| j >= self.joints) {
            return Err(Error::input(
                "joint selection",
                format!("joint {j} out of range 0..{}", self.joints),
            ));
        }
        let xyz = (0..self.frames).flat_map(|f| joints.iter().flat_map(move |&j| self.at(f, j))).collect();
        Ok(Self { frames: self.frames, joints: joints.len(), fps: self.fps, xyz })
    }

    /// Frames `start..end`.
    pub fn slice_frames(&self, start: usize, end: usize) -> Result<Self> {
        if start > end || end > self.frames {
            return Err(Error::input(
                "frame range",
                format!("{start}..{end} is not within 0..{}", self.frames),
            ));
        }
        let row = self.joints * 3;
        Ok(Self {
            frames: end - start,
            joints: self.joints,
            fps: self.fps,
            xyz: self.xyz[start * row..end * row].to_vec(),
        })
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.frames as f64 / self.fps
    }
}

/// Indices of `wanted` joint names in `names`; an error names the first one missing.
pub fn joint_indices(names: &[String], wanted: &[&str]) -> Result<Vec<usize>> {
    wanted
        .iter()
        .map(|w| {
            names.iter().position(|n| n == w).ok_or_else(|| {
                Error::input(
                    "skeleton",
                    format!("no joint named '{w}' (the skeleton has {} joints)", names.len()),
                )
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_and_slice() {
        let xyz: Vec<f64> = (0..2 * 3 * 3).map(f64::from).collect();
        let p = Positions::new(2, 3, 30.0, xyz).unwrap();
        assert_eq!(p.at(1, 2), [15.0, 16.0, 17.0]);
        let s = p.select_joints(&[2, 0]).unwrap();
        assert_eq!(s.at(1, 0), [15.0, 16.0, 17.0]);
        assert_eq!(s.at(1, 1), [9.0, 10.0, 11.0]);
        assert_eq!(p.slice_frames(1, 2).unwrap().at(0, 0), [9.0, 10.0, 11.0]);
        assert!(p.select_joints(&[3]).is_err());
        assert!(p.slice_frames(1, 3).is_err());
        assert!(Positions::new(2, 3, 30.0, vec![0.0; 17]).is_err());
        assert!(Positions::new(1, 1, 0.0, vec![0.0; 3]).is_err());
    }

    #[test]
    fn joint_names_resolve() {
        let names: Vec<String> = ["Hips", "Spine", "Head"].iter().map(|s| s.to_string()).collect();
        assert_eq!(joint_indices(&names, &["Head", "Hips"]).unwrap(), vec![2, 0]);
        let err = joint_indices(&names, &["Neck"]).unwrap_err().to_string();
        assert!(err.contains("Neck"), "{err}");
    }
}
