//! Histograms of moving distance (HMD) and the Hellinger distance (GENEA `calc_histogram.py`,
//! `hellinger_distance.py`; EVALUATION.md §1.5).
//!
//! Per joint and frame, the speed `‖x_{t+1} − x_t‖·fps` (length units / s; with `order` 2 the acceleration
//! `‖x_{t+2} − 2x_{t+1} + x_t‖·fps²`) is counted into bins `[k·w, (k+1)·w)` (the last bin closed, values
//! beyond it dropped, as `np.histogram` with `np.arange(0, max + w, w)`), summed over joints and takes.
//! GENEA's default bins are w = 0.05 up to 49; ZeroEGGS positions are in cm, so [`Bins::ZEGGS_CM`] spans
//! 0–250 cm/s in 1 cm/s steps.

use crate::positions::Positions;
use crate::{Error, Result};

/// Bin edges `0, w, 2w, …` up to `max` (inclusive last edge).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bins {
    pub width: f64,
    pub max: f64,
}

impl Bins {
    /// GENEA's README setting.
    pub const GENEA: Bins = Bins { width: 0.05, max: 49.0 };
    /// For ZeroEGGS speeds in cm/s.
    pub const ZEGGS_CM: Bins = Bins { width: 1.0, max: 250.0 };

    /// Number of bins (`len(np.arange(0, max + w, w)) − 1`).
    pub fn count(&self) -> usize {
        ((self.max + self.width) / self.width).ceil() as usize - 1
    }

    /// The bin of `v`, or `None` outside `[0, last edge]`.
    fn index(&self, v: f64) -> Option<usize> {
        let n = self.count();
        let last_edge = n as f64 * self.width;
        if !(0.0..=last_edge).contains(&v) {
            return None;
        }
        Some(((v / self.width) as usize).min(n - 1))
    }
}

/// Counts per bin (not normalised).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Histogram {
    pub bins: Bins,
    pub counts: Vec<f64>,
}

impl Histogram {
    pub fn new(bins: Bins) -> Result<Self> {
        if !(bins.width > 0.0 && bins.max >= bins.width) {
            return Err(Error::input("histogram bins", format!("need 0 < width ≤ max, got {bins:?}")));
        }
        Ok(Self { bins, counts: vec![0.0; bins.count()] })
    }

    /// Adds the per-joint speeds (`order` 1) or accelerations (`order` 2) of one take.
    pub fn add_take(&mut self, p: &Positions, order: usize) -> Result<()> {
        if !(1..=2).contains(&order) || p.frames <= order {
            return Err(Error::input(
                "histogram",
                format!(
                    "order must be 1 or 2 and below the frame count, got {order} with {} frames",
                    p.frames
                ),
            ));
        }
        let scale = p.fps.powi(order as i32);
        for t in 0..p.frames - order {
            for j in 0..p.joints {
                let (a, b) = (p.at(t, j), p.at(t + 1, j));
                let d: [f64; 3] = if order == 1 {
                    [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
                } else {
                    let c = p.at(t + 2, j);
                    [c[0] - 2.0 * b[0] + a[0], c[1] - 2.0 * b[1] + a[1], c[2] - 2.0 * b[2] + a[2]]
                };
                let v = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * scale;
                if let Some(k) = self.bins.index(v) {
                    self.counts[k] += 1.0;
                }
            }
        }
        Ok(())
    }

    /// Counts divided by their sum (all zeros stay zeros).
    pub fn normalised(&self) -> Vec<f64> {
        let total: f64 = self.counts.iter().sum();
        self.counts.iter().map(|c| if total > 0.0 { c / total } else { 0.0 }).collect()
    }
}

/// Hellinger distance `√(1 − Σᵢ √(pᵢ qᵢ))` between two histograms over the same bins, each normalised to sum 1;
/// 0 for identical shapes, 1 for disjoint support.
pub fn hellinger(p: &Histogram, q: &Histogram) -> Result<f64> {
    if p.bins != q.bins {
        return Err(Error::input("Hellinger distance", format!("bins differ: {:?} vs {:?}", p.bins, q.bins)));
    }
    let (pn, qn) = (p.normalised(), q.normalised());
    if pn.iter().all(|&x| x == 0.0) || qn.iter().all(|&x| x == 0.0) {
        return Err(Error::input(
            "Hellinger distance",
            "a histogram is empty (every value outside the bins)",
        ));
    }
    let bc: f64 = pn.iter().zip(&qn).map(|(a, b)| (a * b).sqrt()).sum();
    Ok((1.0 - bc).max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(speed_per_frame: f64, frames: usize) -> Positions {
        let xyz = (0..frames).flat_map(|t| [t as f64 * speed_per_frame, 0.0, 0.0]).collect();
        Positions::new(frames, 1, 10.0, xyz).unwrap()
    }

    #[test]
    fn bins_follow_numpy_arange() {
        assert_eq!(Bins::GENEA.count(), 980);
        let b = Bins { width: 1.0, max: 3.0 };
        assert_eq!(b.count(), 3);
        assert_eq!(b.index(3.0), Some(2));
        assert_eq!(b.index(3.01), None);
        assert_eq!(b.index(0.99), Some(0));
    }

    #[test]
    fn hellinger_identical_and_disjoint() {
        let bins = Bins { width: 1.0, max: 10.0 };
        let mut slow = Histogram::new(bins).unwrap();
        slow.add_take(&line(0.15, 5), 1).unwrap(); // 1.5 units/s
        let mut fast = Histogram::new(bins).unwrap();
        fast.add_take(&line(0.55, 5), 1).unwrap(); // 5.5 units/s
        assert_eq!(slow.counts[1], 4.0);
        assert!(hellinger(&slow, &slow).unwrap().abs() < 1e-12);
        assert!((hellinger(&slow, &fast).unwrap() - 1.0).abs() < 1e-12);
        assert!(hellinger(&slow, &Histogram::new(Bins::GENEA).unwrap()).is_err());
    }
}
