//! Diversity (EVALUATION.md §1.4).
//!
//! * [`L1Diversity`]: BEAT/EMAGE `L1div`. For each take X (frames × D coordinates) with per-coordinate mean
//!   pose μ over its frames, `sum += Σ_t Σ_d |X[t,d] − μ_d|` and `frames += T`; the value is `sum / frames`,
//!   the average per-frame L1 distance to the take's mean pose, in length units (summed over all
//!   coordinates, so it grows with the joint count).
//! * [`pairwise_feature_diversity`]: Trimodal/DiffSHEG style, the mean L2 distance of random disjoint pairs of
//!   feature vectors.

use crate::positions::Positions;
use crate::{Error, Result};

/// Running L1div over a set of takes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct L1Diversity {
    sum: f64,
    frames: usize,
}

impl L1Diversity {
    pub fn add(&mut self, p: &Positions) {
        let width = p.joints * 3;
        let mut mean = vec![0.0; width];
        for t in 0..p.frames {
            mean.iter_mut().zip(p.frame(t)).for_each(|(m, x)| *m += x);
        }
        mean.iter_mut().for_each(|m| *m /= p.frames.max(1) as f64);
        for t in 0..p.frames {
            self.sum += p.frame(t).iter().zip(&mean).map(|(x, m)| (x - m).abs()).sum::<f64>();
        }
        self.frames += p.frames;
    }

    /// `None` before any frame was added.
    pub fn value(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.sum / self.frames as f64)
    }
}

/// Mean L2 distance between `pairs` random disjoint pairs of rows of `features` (rows × dims), drawn with
/// a deterministic generator from `seed` (without replacement: needs 2·pairs ≤ rows).
pub fn pairwise_feature_diversity(
    features: &[f64],
    rows: usize,
    dims: usize,
    pairs: usize,
    seed: u64,
) -> Result<f64> {
    if features.len() != rows * dims || pairs == 0 || 2 * pairs > rows {
        return Err(Error::input(
            "feature diversity",
            format!(
                "{pairs} disjoint pairs need at least {} rows of {dims} values, got {} values",
                2 * pairs,
                features.len()
            ),
        ));
    }
    let mut order: Vec<usize> = (0..rows).collect();
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    for i in (1..rows).rev() {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        order.swap(i, (state >> 33) as usize % (i + 1));
    }
    let row = |i: usize| &features[order[i] * dims..(order[i] + 1) * dims];
    let total: f64 = (0..pairs)
        .map(|k| row(2 * k).iter().zip(row(2 * k + 1)).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt())
        .sum();
    Ok(total / pairs as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l1div_of_two_frames() {
        // One joint at x = 0 and x = 2: mean 1, each frame 1 away.
        let p = Positions::new(2, 1, 30.0, vec![0.0, 0.0, 0.0, 2.0, 0.0, 0.0]).unwrap();
        let mut d = L1Diversity::default();
        assert_eq!(d.value(), None);
        d.add(&p);
        assert_eq!(d.value(), Some(1.0));
        // A still take adds frames but no distance.
        d.add(&Positions::new(2, 1, 30.0, vec![5.0; 6]).unwrap());
        assert_eq!(d.value(), Some(0.5));
    }

    #[test]
    fn pairwise_diversity() {
        // Rows alternate between 0 and 3 in every dim... all rows equal → 0; two clusters → positive.
        let same = vec![1.0; 8 * 2];
        assert_eq!(pairwise_feature_diversity(&same, 8, 2, 4, 1).unwrap(), 0.0);
        let spread: Vec<f64> = (0..8).flat_map(|i| [i as f64, 0.0]).collect();
        let d = pairwise_feature_diversity(&spread, 8, 2, 4, 1).unwrap();
        assert!((1.0..=7.0).contains(&d), "{d}");
        assert_eq!(d, pairwise_feature_diversity(&spread, 8, 2, 4, 1).unwrap());
        assert!(pairwise_feature_diversity(&spread, 8, 2, 5, 1).is_err());
    }
}
