//! Feature extractors for latent-space FGD, fitted to reference motion, with an emotion classifier on
//! their features (EVALUATION.md §1.2, §1.8 items 2 and 6).
//!
//! Both kinds read z-normalised windows of joint positions ([`crate::windows`]; statistics of the
//! reference takes) and map each window to a `latent`-d vector:
//! * [`Embedding::Autoencoder`]: the GENEA convolutional autoencoder's encoder ([`crate::autoencoder`]),
//!   trained to reconstruct the reference windows.
//! * [`Embedding::Pca`]: the windows, flattened and centred, projected onto their top principal axes (the
//!   optimal linear autoencoder; fast, no training).
//!
//! The checkpoint ([`Extractor::save`], safetensors) records everything needed to reproduce the features:
//! joint names, fps, window, normalisation, weights, and the classifier.

mod file;

use crate::autoencoder::{channel_major, Autoencoder, TrainOptions};
use crate::classifier::{ClassifierKind, EmotionClassifier};
use crate::frechet::Gaussian;
use crate::positions::Positions;
use crate::windows::{Normaliser, WindowSpec};
use crate::{Error, Result};
use faer::Side;
use rayon::prelude::*;
use std::path::Path;

/// A fitted extractor (and optional classifier).
#[derive(Debug, Clone, PartialEq)]
pub struct Extractor {
    /// Joint names the positions are taken from, in order.
    pub joints: Vec<String>,
    /// Frame rate the windows are defined at.
    pub fps: f64,
    pub window: WindowSpec,
    pub normaliser: Normaliser,
    pub embedding: Embedding,
    pub classifier: Option<EmotionClassifier>,
    /// Mean training loss per epoch (autoencoder; empty for PCA).
    pub training_loss: Vec<f64>,
}

/// How windows become latent vectors.
#[derive(Debug, Clone, PartialEq)]
pub enum Embedding {
    Pca(Pca),
    Autoencoder(Autoencoder),
}

/// A linear embedding onto principal axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Pca {
    /// Mean of the flattened normalised reference windows (window.frames × joints × 3).
    pub window_mean: Vec<f64>,
    /// `latent × dims`, row-major, each row a unit principal axis, largest variance first.
    pub components: Vec<f64>,
    /// Variance of the reference windows along each axis.
    pub explained_variance: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExtractorKind {
    #[default]
    Autoencoder,
    Pca,
}

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtractorConfig {
    pub kind: ExtractorKind,
    pub window: WindowSpec,
    pub latent: usize,
    pub classifier: ClassifierKind,
    /// Autoencoder training (its seed also seeds the initialisation and the classifier).
    pub training: TrainOptions,
}

impl Default for ExtractorConfig {
    /// GENEA: 30-frame windows, stride 15, 32-d latent.
    fn default() -> Self {
        Self {
            kind: ExtractorKind::Autoencoder,
            window: WindowSpec::GENEA_30,
            latent: 32,
            classifier: ClassifierKind::Softmax,
            training: TrainOptions::default(),
        }
    }
}

impl Extractor {
    /// Fits a PCA extractor to reference takes (positions of `joints`, all at `fps`); `labels` (one per
    /// take, optional) train the default (softmax) classifier when at least two emotions are present.
    pub fn train(
        takes: &[&Positions],
        labels: &[Option<String>],
        joints: Vec<String>,
        window: WindowSpec,
        latent: usize,
    ) -> Result<Self> {
        let config =
            ExtractorConfig { kind: ExtractorKind::Pca, window, latent, ..ExtractorConfig::default() };
        Self::train_with(takes, labels, joints, &config, &mut |_, _| {})
    }

    /// Fits the configured extractor; `on_epoch(epoch, loss)` reports autoencoder training progress.
    pub fn train_with(
        takes: &[&Positions],
        labels: &[Option<String>],
        joints: Vec<String>,
        config: &ExtractorConfig,
        on_epoch: &mut dyn FnMut(usize, f64),
    ) -> Result<Self> {
        let fps = check_takes(takes, joints.len())?;
        let normaliser = Normaliser::fit(takes)?;
        let window = config.window;
        let width = joints.len() * 3;
        let dims = window.frames * width;
        let mut all = Vec::new();
        for p in takes {
            all.extend(normaliser.windows(p, window)?);
        }
        let rows = all.len() / dims;
        if config.latent == 0 || config.latent > dims || rows < 2 {
            return Err(Error::input(
                "extractor",
                format!(
                    "latent size {} needs 1..={dims} and at least 2 windows; the takes give {rows}",
                    config.latent
                ),
            ));
        }
        let (embedding, training_loss) = match config.kind {
            ExtractorKind::Pca => (Embedding::Pca(Pca::fit(&all, rows, dims, config.latent)?), Vec::new()),
            ExtractorKind::Autoencoder => {
                let mut ae = Autoencoder::genea(width, window.frames, config.latent, config.training.seed)?;
                let windows = channel_major(&all, window.frames, width);
                let opts = TrainOptions { seed: config.training.seed.wrapping_add(1), ..config.training };
                let losses = ae.train(&windows, &opts, on_epoch)?;
                (Embedding::Autoencoder(ae), losses)
            }
        };
        let mut ex = Self { joints, fps, window, normaliser, embedding, classifier: None, training_loss };
        ex.classifier = ex.train_classifier(takes, labels, config.classifier, config.training.seed)?;
        Ok(ex)
    }

    /// Fits a PCA extractor to every `.bvh` take in `dir` (see [`Extractor::train_from_dir_with`]).
    pub fn train_from_dir(dir: &Path, window: WindowSpec, latent: usize) -> Result<Self> {
        let config =
            ExtractorConfig { kind: ExtractorKind::Pca, window, latent, ..ExtractorConfig::default() };
        Self::train_from_dir_with(dir, &config, &mut |_, _| {})
    }

    /// Fits to every `.bvh` take in `dir` (upper-body joints [`crate::beat::ZEGGS_UPPER_BODY`]), labelled by
    /// the emotion in its file name.
    pub fn train_from_dir_with(
        dir: &Path,
        config: &ExtractorConfig,
        on_epoch: &mut dyn FnMut(usize, f64),
    ) -> Result<Self> {
        let files = crate::take::bvh_files(dir)?;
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
        Self::train_with(&takes.iter().collect::<Vec<_>>(), &labels, joints, config, on_epoch)
    }

    pub fn kind(&self) -> ExtractorKind {
        match self.embedding {
            Embedding::Pca(_) => ExtractorKind::Pca,
            Embedding::Autoencoder(_) => ExtractorKind::Autoencoder,
        }
    }

    pub fn latent(&self) -> usize {
        match &self.embedding {
            Embedding::Pca(p) => p.explained_variance.len(),
            Embedding::Autoencoder(ae) => ae.latent(),
        }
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
        Ok(match &self.embedding {
            Embedding::Pca(pca) => pca.project(&w),
            Embedding::Autoencoder(ae) => {
                let windows = channel_major(&w, self.window.frames, self.normaliser.mean.len());
                let z: Vec<Vec<f32>> = windows.par_iter().map(|x| ae.encode(x)).collect();
                z.iter().flatten().map(|&v| f64::from(v)).collect()
            }
        })
    }

    fn train_classifier(
        &self,
        takes: &[&Positions],
        labels: &[Option<String>],
        kind: ClassifierKind,
        seed: u64,
    ) -> Result<Option<EmotionClassifier>> {
        if labels.len() != takes.len() {
            return Ok(None);
        }
        let (mut features, mut targets, mut names) = (Vec::new(), Vec::new(), Vec::<String>::new());
        for (p, label) in takes.iter().zip(labels) {
            let Some(label) = label else { continue };
            let z = self.encode(p)?;
            if z.is_empty() {
                continue;
            }
            let c = names.iter().position(|n| n == label).unwrap_or_else(|| {
                names.push(label.clone());
                names.len() - 1
            });
            targets.extend(std::iter::repeat_n(c, z.len() / self.latent()));
            features.extend(z);
        }
        if names.len() < 2 {
            return Ok(None);
        }
        EmotionClassifier::fit(kind, names, &features, &targets, self.latent(), seed).map(Some)
    }

    /// Writes the checkpoint (safetensors with a JSON header), atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        file::save(self, path)
    }

    /// Reads a checkpoint written by [`Extractor::save`]; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self> {
        file::load(path)
    }
}

/// The shared fps of the takes, checking their joint count.
fn check_takes(takes: &[&Positions], joints: usize) -> Result<f64> {
    let fps = takes.first().map(|p| p.fps).ok_or_else(|| Error::input("extractor", "no reference takes"))?;
    if let Some(p) = takes.iter().find(|p| (p.fps - fps).abs() > 1e-6 * fps || p.joints != joints) {
        return Err(Error::input(
            "extractor",
            format!(
                "takes must share fps {fps} and {joints} joints; one has {} fps, {} joints",
                p.fps, p.joints
            ),
        ));
    }
    Ok(fps)
}

impl Pca {
    /// The top `latent` principal axes of `rows × dims` samples.
    pub fn fit(samples: &[f64], rows: usize, dims: usize, latent: usize) -> Result<Self> {
        let g = Gaussian::fit(samples, rows, dims)?;
        let evd = g.cov.self_adjoint_eigen(Side::Lower).map_err(|e| Error::Numeric(format!("PCA: {e:?}")))?;
        let (u, s) = (evd.U(), evd.S().column_vector());
        let axes: Vec<usize> = (0..dims).rev().take(latent).collect();
        let components = axes.iter().flat_map(|&k| (0..dims).map(move |i| u[(i, k)])).collect();
        let explained_variance = axes.iter().map(|&k| s[k].max(0.0)).collect();
        Ok(Self { window_mean: g.mean, components, explained_variance })
    }

    /// Projections of flattened windows (`count × dims`).
    pub fn project(&self, windows: &[f64]) -> Vec<f64> {
        let dims = self.window_mean.len();
        let mut out = Vec::with_capacity(windows.len() / dims * self.explained_variance.len());
        for win in windows.chunks_exact(dims) {
            for axis in self.components.chunks_exact(dims) {
                out.push(win.iter().zip(&self.window_mean).zip(axis).map(|((x, m), a)| (x - m) * a).sum());
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
