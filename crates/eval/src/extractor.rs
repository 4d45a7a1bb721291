//! A feature extractor for latent-space FGD, fitted to reference motion, and a small emotion classifier on
//! its features (EVALUATION.md §1.2, §1.8 items 2 and 6).
//!
//! The extractor is linear: z-normalised windows of upper-body joint positions ([`crate::windows`]),
//! flattened, centred and projected onto their top `latent` principal axes (the optimal linear
//! autoencoder). It stands in for GENEA's convolutional autoencoder (32-d latent), which is not built here;
//! its checkpoint records everything needed to reproduce features: joints, fps, window, normalisation,
//! window mean and components. The classifier is a Gaussian naive-Bayes model in latent space: per emotion,
//! the mean and variance of each latent coordinate over the reference windows; a window goes to the emotion
//! of highest likelihood (equal priors), so both pose and amplitude differences count.

use crate::frechet::Gaussian;
use crate::positions::Positions;
use crate::windows::{Normaliser, WindowSpec};
use crate::{Error, Result};
use faer::Side;
use std::path::Path;

/// Checkpoint format version.
const FORMAT: &str = "ohgesture-eval-extractor-pca-v1";

/// A fitted extractor (and optional classifier), serialised as JSON.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Extractor {
    pub format: String,
    /// Joint names the positions are taken from, in order.
    pub joints: Vec<String>,
    /// Frame rate the windows are defined at.
    pub fps: f64,
    pub window: WindowSpec,
    pub normaliser: Normaliser,
    /// Mean of the flattened normalised reference windows (window.frames × joints × 3).
    pub window_mean: Vec<f64>,
    /// `latent × dims`, row-major, each row a unit principal axis, largest variance first.
    pub components: Vec<f64>,
    /// Variance of the reference windows along each axis.
    pub explained_variance: Vec<f64>,
    pub classifier: Option<EmotionClassifier>,
}

/// Gaussian naive-Bayes emotion classifier in latent space.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct EmotionClassifier {
    pub labels: Vec<String>,
    /// Per-label mean of each latent coordinate, `labels × latent`, row-major.
    pub centroids: Vec<f64>,
    /// Per-label variance of each latent coordinate (floored), `labels × latent`, row-major.
    pub variances: Vec<f64>,
}

/// Variance floor of the classifier, relative to the largest reference variance along the axis.
const VARIANCE_FLOOR: f64 = 1e-6;

impl Extractor {
    /// Fits to reference takes (positions of `joints`, all at `fps`); `labels` (one per take, optional)
    /// train the classifier when at least two distinct emotions are present.
    pub fn train(
        takes: &[&Positions],
        labels: &[Option<String>],
        joints: Vec<String>,
        window: WindowSpec,
        latent: usize,
    ) -> Result<Self> {
        let fps =
            takes.first().map(|p| p.fps).ok_or_else(|| Error::input("extractor", "no reference takes"))?;
        if let Some(p) = takes.iter().find(|p| (p.fps - fps).abs() > 1e-6 * fps || p.joints != joints.len()) {
            return Err(Error::input(
                "extractor",
                format!(
                    "takes must share fps {fps} and {} joints; one has {} fps, {} joints",
                    joints.len(),
                    p.fps,
                    p.joints
                ),
            ));
        }
        let normaliser = Normaliser::fit(takes)?;
        let dims = window.frames * joints.len() * 3;
        let mut all = Vec::new();
        for p in takes {
            all.extend(normaliser.windows(p, window)?);
        }
        let rows = all.len() / dims;
        if latent == 0 || latent > dims || rows < 2 {
            return Err(Error::input(
                "extractor",
                format!(
                    "latent size {latent} needs 1..={dims} and at least 2 windows; the takes give {rows}"
                ),
            ));
        }
        let g = Gaussian::fit(&all, rows, dims)?;
        let evd = g.cov.self_adjoint_eigen(Side::Lower).map_err(|e| Error::Numeric(format!("PCA: {e:?}")))?;
        let (u, s) = (evd.U(), evd.S().column_vector());
        let axes: Vec<usize> = (0..dims).rev().take(latent).collect();
        let components = axes.iter().flat_map(|&k| (0..dims).map(move |i| u[(i, k)])).collect();
        let explained_variance = axes.iter().map(|&k| s[k].max(0.0)).collect();
        let mut ex = Self {
            format: FORMAT.into(),
            joints,
            fps,
            window,
            normaliser,
            window_mean: g.mean,
            components,
            explained_variance,
            classifier: None,
        };
        ex.classifier = ex.train_classifier(takes, labels)?;
        Ok(ex)
    }

    /// Fits to every `.bvh` take in `dir` (upper-body joints [`crate::beat::ZEGGS_UPPER_BODY`]), labelled by
    /// the emotion in its file name.
    pub fn train_from_dir(dir: &Path, window: WindowSpec, latent: usize) -> Result<Self> {
        let files = crate::report::bvh_files(dir)?;
        if files.is_empty() {
            return Err(Error::input(dir.display().to_string(), "no .bvh files"));
        }
        let mut takes = Vec::new();
        let mut labels = Vec::new();
        for (name, path) in &files {
            takes.push(crate::take::Take::read_bvh(path)?.select(&crate::beat::ZEGGS_UPPER_BODY)?);
            labels.push(crate::emotion::emotion_of_name(name).map(str::to_string));
        }
        let joints = crate::beat::ZEGGS_UPPER_BODY.iter().map(|s| s.to_string()).collect();
        Self::train(&takes.iter().collect::<Vec<_>>(), &labels, joints, window, latent)
    }

    pub fn latent(&self) -> usize {
        self.explained_variance.len()
    }

    /// Latent features of a take's windows, `windows × latent` row-major.
    pub fn encode(&self, p: &Positions) -> Result<Vec<f64>> {
        if (p.fps - self.fps).abs() > 1e-6 * self.fps {
            return Err(Error::input(
                "extractor",
                format!("take is at {} fps, the extractor at {}", p.fps, self.fps),
            ));
        }
        let w = self.normaliser.windows(p, self.window)?;
        let dims = self.window_mean.len();
        let mut out = Vec::with_capacity(w.len() / dims * self.latent());
        for win in w.chunks_exact(dims) {
            for axis in self.components.chunks_exact(dims) {
                out.push(win.iter().zip(&self.window_mean).zip(axis).map(|((x, m), a)| (x - m) * a).sum());
            }
        }
        Ok(out)
    }

    fn train_classifier(
        &self,
        takes: &[&Positions],
        labels: &[Option<String>],
    ) -> Result<Option<EmotionClassifier>> {
        let mut names: Vec<String> = labels.iter().flatten().cloned().collect();
        names.sort();
        names.dedup();
        if names.len() < 2 || labels.len() != takes.len() {
            return Ok(None);
        }
        let k = self.latent();
        let mut per_label: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (p, label) in takes.iter().zip(labels) {
            if let Some(c) = label.as_ref().and_then(|l| names.iter().position(|n| n == l)) {
                per_label[c].extend(self.encode(p)?);
            }
        }
        let (mut labels, mut centroids, mut variances) = (Vec::new(), Vec::new(), Vec::new());
        for (name, z) in names.iter().zip(&per_label) {
            let n = z.len() / k;
            if n == 0 {
                continue;
            }
            let mean: Vec<f64> =
                (0..k).map(|d| z.chunks_exact(k).map(|w| w[d]).sum::<f64>() / n as f64).collect();
            let var = (0..k).map(|d| {
                let v = z.chunks_exact(k).map(|w| (w[d] - mean[d]).powi(2)).sum::<f64>() / n as f64;
                v.max(VARIANCE_FLOOR * self.explained_variance[0].max(f64::MIN_POSITIVE))
            });
            labels.push(name.clone());
            centroids.extend(mean.iter().copied());
            variances.extend(var);
        }
        Ok((labels.len() >= 2).then_some(EmotionClassifier { labels, centroids, variances }))
    }

    /// Writes the checkpoint as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes =
            serde_json::to_vec(self).map_err(|e| Error::Numeric(format!("extractor to JSON: {e}")))?;
        Ok(fileio::write_atomic(path, &bytes)?)
    }

    /// Reads a checkpoint written by [`Extractor::save`], checking its format and sizes.
    pub fn load(path: &Path) -> Result<Self> {
        let what = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        let ex: Self = serde_json::from_slice(&bytes)
            .map_err(|e| Error::input(&what, format!("not an extractor checkpoint: {e}")))?;
        let dims = ex.window.frames * ex.joints.len() * 3;
        let k = ex.explained_variance.len();
        let ok = ex.format == FORMAT
            && ex.window_mean.len() == dims
            && ex.components.len() == k * dims
            && ex.normaliser.mean.len() == ex.joints.len() * 3
            && ex.classifier.as_ref().is_none_or(|c| {
                c.centroids.len() == c.labels.len() * k && c.variances.len() == c.labels.len() * k
            });
        if !ok {
            return Err(Error::input(
                what,
                format!("checkpoint sizes are inconsistent or format is not {FORMAT}"),
            ));
        }
        Ok(ex)
    }
}

impl EmotionClassifier {
    /// The label of highest Gaussian likelihood for one latent vector.
    pub fn predict(&self, z: &[f64]) -> &str {
        let k = z.len();
        let neg_log_likelihood = |c: usize| {
            let (m, v) = (&self.centroids[c * k..(c + 1) * k], &self.variances[c * k..(c + 1) * k]);
            z.iter().zip(m).zip(v).map(|((x, m), v)| (x - m) * (x - m) / v + v.ln()).sum::<f64>()
        };
        let best = (0..self.labels.len())
            .min_by(|&a, &b| neg_log_likelihood(a).total_cmp(&neg_log_likelihood(b)))
            .expect("at least two labels");
        &self.labels[best]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One joint moving along x with the given amplitude (a sine) at 30 fps.
    fn wave(amplitude: f64, frames: usize, phase: f64) -> Positions {
        let xyz = (0..frames)
            .flat_map(|t| [amplitude * (t as f64 * 0.3 + phase).sin(), 0.1 * t as f64, 1.0])
            .collect();
        Positions::new(frames, 1, 30.0, xyz).unwrap()
    }

    #[test]
    fn train_encode_classify_and_round_trip() {
        let (calm, big) = (wave(1.0, 200, 0.0), wave(5.0, 200, 1.0));
        let labels = [Some("Sad".to_string()), Some("Angry".to_string())];
        let spec = WindowSpec { frames: 10, stride: 5 };
        let ex = Extractor::train(&[&calm, &big], &labels, vec!["Hand".into()], spec, 4).unwrap();
        assert_eq!(ex.latent(), 4);
        assert!(ex.explained_variance.windows(2).all(|w| w[0] >= w[1]));
        let z = ex.encode(&wave(5.0, 60, 2.0)).unwrap();
        let c = ex.classifier.as_ref().unwrap();
        assert!(z.chunks_exact(4).all(|w| c.predict(w) == "Angry"));

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.json");
        ex.save(&path).unwrap();
        let back = Extractor::load(&path).unwrap();
        let (a, b) = (back.encode(&calm).unwrap(), ex.encode(&calm).unwrap());
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12), "JSON round trip changed the features");
        std::fs::write(&path, b"{}").unwrap();
        assert!(Extractor::load(&path).is_err());
    }

    #[test]
    fn bad_sizes_are_errors() {
        let p = wave(1.0, 20, 0.0);
        let spec = WindowSpec { frames: 10, stride: 5 };
        assert!(Extractor::train(&[&p], &[None], vec!["Hand".into()], spec, 31).is_err());
        assert!(Extractor::train(&[&p], &[None], vec!["A".into(), "B".into()], spec, 2).is_err());
        let ex = Extractor::train(&[&p], &[None], vec!["Hand".into()], spec, 2).unwrap();
        assert!(ex.classifier.is_none());
        let mut fast = p.clone();
        fast.fps = 60.0;
        assert!(ex.encode(&fast).is_err());
    }
}
