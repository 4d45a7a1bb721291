//! What the demo measures: the evaluation report of the held-out takes, and how often the emotion
//! asked for is the one a classifier sees.

use crate::Layout;
use anyhow::Context;
use eval::extractor::Extractor;
use eval::report::{evaluate_dirs, ReportConfig};
use std::path::Path;

/// The evaluation report of the held-out takes and the emotion accuracy over every emotion rendering.
pub struct Figures {
    /// `reference/` against `generated/` (each held-out take in its own emotion).
    pub report: eval::report::Report,
    /// Fraction of windows of `emotions/*.bvh` (every held-out take in every emotion) that the
    /// classifier, trained on the corpus's training takes, assigns to the emotion asked for.
    pub accuracy: f64,
}

pub(crate) fn evaluate(out: &Layout, held_out: &[(String, String)]) -> anyhow::Result<Figures> {
    let extractor = training_extractor(&out.dir("corpus"), held_out)?;
    let config = ReportConfig { audio_dir: Some(out.dir("reference")), ..ReportConfig::default() };
    let report = evaluate_dirs(&out.dir("reference"), &out.dir("generated"), &config, Some(&extractor))?;
    let (mut hits, mut windows) = (0, 0);
    let classifier = extractor.classifier.as_ref().context("the extractor has a classifier")?;
    let k = extractor.latent();
    for (stem, _) in held_out {
        for emotion in model::EMOTIONS {
            let path = out.dir("emotions").join(format!("{emotion}_from_{stem}.bvh"));
            let take = eval::take::Take::read_bvh(&path)?.select(&eval::beat::ZEGGS_UPPER_BODY)?;
            let z = extractor.encode(&take)?;
            hits += z.chunks_exact(k).filter(|z| classifier.predict(z) == emotion).count();
            windows += z.len() / k;
        }
    }
    Ok(Figures { report, accuracy: hits as f64 / windows.max(1) as f64 })
}

/// The FGD extractor and emotion classifier, fitted to the corpus's training takes.
fn training_extractor(corpus: &Path, held_out: &[(String, String)]) -> anyhow::Result<Extractor> {
    let mut takes = Vec::new();
    let mut labels = Vec::new();
    for (stem, path) in eval::take::bvh_files(corpus)? {
        if held_out.iter().any(|(h, _)| *h == stem) {
            continue;
        }
        takes.push(eval::take::Take::read_bvh(&path)?.select(&eval::beat::ZEGGS_UPPER_BODY)?);
        labels.push(eval::emotion::emotion_of_name(&stem).map(str::to_string));
    }
    let joints = eval::beat::ZEGGS_UPPER_BODY.iter().map(|s| s.to_string()).collect();
    let takes: Vec<_> = takes.iter().collect();
    Ok(Extractor::train(&takes, &labels, joints, eval::windows::WindowSpec::GENEA_30, 16)?)
}
