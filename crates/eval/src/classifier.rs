//! Emotion classifiers on latent window features (EVALUATION.md §1.8 item 6): trained on reference
//! motion, applied to generated motion.
//!
//! * [`ClassifierKind::Softmax`] (default): a one-hidden-layer MLP (`latent → 32 → LeakyReLU → labels`,
//!   softmax cross-entropy with class-balanced weights) on standardised features, full-batch Adam,
//!   seeded init: deterministic.
//! * [`ClassifierKind::NaiveBayes`]: per label, the mean and variance of each feature; a window goes to the
//!   label of highest Gaussian likelihood (equal priors).

use crate::nn::{cross_entropy, Adam, Layer, Net};
use crate::{Error, Result};

/// Hidden width of the softmax classifier.
pub const HIDDEN: usize = 32;
/// Full-batch Adam steps of the softmax classifier.
pub const STEPS: usize = 300;
/// Naive-Bayes variance floor, relative to the largest feature variance over all windows.
const VARIANCE_FLOOR: f64 = 1e-6;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClassifierKind {
    #[default]
    Softmax,
    NaiveBayes,
}

/// A trained classifier: `labels[i]` is class `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct EmotionClassifier {
    pub labels: Vec<String>,
    pub model: ClassifierModel,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ClassifierModel {
    /// Feature standardisation (`(z − mean) / std`) and the MLP.
    Softmax { mean: Vec<f64>, std: Vec<f64>, net: Net },
    /// Per-label means and floored variances, `labels × features` row-major.
    NaiveBayes { centroids: Vec<f64>, variances: Vec<f64> },
}

impl ClassifierKind {
    pub fn name(&self) -> &'static str {
        match self {
            ClassifierKind::Softmax => "softmax",
            ClassifierKind::NaiveBayes => "naive-bayes",
        }
    }
}

impl EmotionClassifier {
    /// Fits to `features` (`targets.len() × dims`, row-major) with `targets[i]` indexing `labels`.
    pub fn fit(
        kind: ClassifierKind,
        labels: Vec<String>,
        features: &[f64],
        targets: &[usize],
        dims: usize,
        seed: u64,
    ) -> Result<Self> {
        let mut counts = vec![0usize; labels.len()];
        for &t in targets {
            if let Some(c) = counts.get_mut(t) {
                *c += 1;
            }
        }
        let in_range = targets.iter().all(|&t| t < labels.len());
        if dims == 0 || !in_range || features.len() != targets.len() * dims || counts.contains(&0) {
            return Err(Error::input(
                "emotion classifier",
                format!("needs windows of every label {labels:?} (counts {counts:?}) with {dims} features"),
            ));
        }
        let (mean, std) = column_stats(features, dims);
        let model = match kind {
            ClassifierKind::NaiveBayes => {
                let floor =
                    VARIANCE_FLOOR * std.iter().fold(0.0f64, |m, s| m.max(s * s)).max(f64::MIN_POSITIVE);
                let (mut centroids, mut variances) = (Vec::new(), Vec::new());
                for c in 0..labels.len() {
                    let rows: Vec<f64> = features
                        .chunks_exact(dims)
                        .zip(targets)
                        .filter(|(_, &t)| t == c)
                        .flat_map(|(r, _)| r.iter().copied())
                        .collect();
                    let (m, s) = column_stats(&rows, dims);
                    centroids.extend(m);
                    variances.extend(s.iter().map(|s| (s * s).max(floor)));
                }
                ClassifierModel::NaiveBayes { centroids, variances }
            }
            ClassifierKind::Softmax => {
                let layers = vec![
                    Layer::Linear { cin: dims, cout: HIDDEN },
                    Layer::LeakyRelu { slope: crate::autoencoder::SLOPE },
                    Layer::Linear { cin: HIDDEN, cout: labels.len() },
                ];
                let mut net = Net::new(layers, (dims, 1), seed)?;
                let inputs: Vec<Vec<f32>> =
                    features.chunks_exact(dims).map(|z| standardise(z, &mean, &std)).collect();
                let refs: Vec<&[f32]> = inputs.iter().map(Vec::as_slice).collect();
                // Each class contributes equally: a sample weighs 1 / (classes · class count).
                let scale: Vec<f32> = targets.iter().map(|&t| (labels.len() * counts[t]) as f32).collect();
                let mut adam = Adam::new(net.params.len(), 1e-2, 0.9, 0.999);
                for _ in 0..STEPS {
                    let (_, grad) = net.batch_gradient(&refs, |i, y| cross_entropy(y, targets[i], scale[i]));
                    adam.step(&mut net.params, &grad);
                }
                ClassifierModel::Softmax { mean, std, net }
            }
        };
        Ok(Self { labels, model })
    }

    pub fn kind(&self) -> ClassifierKind {
        match self.model {
            ClassifierModel::Softmax { .. } => ClassifierKind::Softmax,
            ClassifierModel::NaiveBayes { .. } => ClassifierKind::NaiveBayes,
        }
    }

    /// The most likely label of one feature vector.
    pub fn predict(&self, z: &[f64]) -> &str {
        let k = z.len();
        let scores: Vec<f64> = match &self.model {
            ClassifierModel::Softmax { mean, std, net } => {
                let logits = net.forward_range(&standardise(z, mean, std), 0..net.layers().len());
                logits.iter().map(|&v| f64::from(v)).collect()
            }
            ClassifierModel::NaiveBayes { centroids, variances } => (0..self.labels.len())
                .map(|c| {
                    let (m, v) = (&centroids[c * k..(c + 1) * k], &variances[c * k..(c + 1) * k]);
                    -z.iter().zip(m).zip(v).map(|((x, m), v)| (x - m) * (x - m) / v + v.ln()).sum::<f64>()
                })
                .collect(),
        };
        let best = (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b])).unwrap_or(0);
        &self.labels[best]
    }
}

fn standardise(z: &[f64], mean: &[f64], std: &[f64]) -> Vec<f32> {
    z.iter().zip(mean).zip(std).map(|((z, m), s)| ((z - m) / s) as f32).collect()
}

/// Per-column mean and standard deviation (1 where a column is constant).
fn column_stats(rows: &[f64], dims: usize) -> (Vec<f64>, Vec<f64>) {
    let n = (rows.len() / dims).max(1) as f64;
    let mean: Vec<f64> = (0..dims).map(|d| rows.chunks_exact(dims).map(|r| r[d]).sum::<f64>() / n).collect();
    let std = (0..dims)
        .map(|d| (rows.chunks_exact(dims).map(|r| (r[d] - mean[d]).powi(2)).sum::<f64>() / n).sqrt())
        .map(|s| if s > 1e-12 { s } else { 1.0 })
        .collect();
    (mean, std)
}

#[cfg(test)]
mod tests {
    use super::*;
    use splitmix::SplitMix64;

    /// Three labels as noisy clusters in 2-d, one of them elongated.
    fn clusters(per: usize) -> (Vec<f64>, Vec<usize>) {
        let mut rng = SplitMix64::new(5);
        let centres = [(0.0, 0.0), (3.0, 0.0), (0.0, 3.0)];
        let mut z = Vec::new();
        let mut t = Vec::new();
        for (c, (x, y)) in centres.iter().enumerate() {
            for _ in 0..per {
                z.extend([x + f64::from(rng.symmetric_f32(1.0)), y + f64::from(rng.symmetric_f32(1.0))]);
                t.push(c);
            }
        }
        (z, t)
    }

    #[test]
    fn both_kinds_separate_clusters() {
        let (z, t) = clusters(40);
        let labels: Vec<String> = ["Neutral", "Sad", "Happy"].iter().map(|s| s.to_string()).collect();
        for kind in [ClassifierKind::Softmax, ClassifierKind::NaiveBayes] {
            let c = EmotionClassifier::fit(kind, labels.clone(), &z, &t, 2, 1).unwrap();
            assert_eq!(c.kind(), kind);
            let hits = z.chunks_exact(2).zip(&t).filter(|(z, &t)| c.predict(z) == labels[t]).count();
            assert!(hits as f64 / t.len() as f64 > 0.9, "{kind:?}: {hits} of {}", t.len());
            assert_eq!(c.predict(&[3.2, -0.1]), "Sad");
        }
        let again = EmotionClassifier::fit(ClassifierKind::Softmax, labels.clone(), &z, &t, 2, 1).unwrap();
        assert_eq!(again, EmotionClassifier::fit(ClassifierKind::Softmax, labels, &z, &t, 2, 1).unwrap());
    }

    #[test]
    fn a_label_without_windows_is_an_error() {
        let labels = vec!["A".to_string(), "B".to_string()];
        assert!(EmotionClassifier::fit(ClassifierKind::Softmax, labels, &[0.0, 1.0], &[0, 0], 1, 0).is_err());
    }
}
