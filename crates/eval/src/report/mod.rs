//! The evaluation report: every metric over a reference set and a generated set of takes paired by name.
//!
//! * Per pair: beat consistency of the reference and of the generated take against the take's speech
//!   (when `<name>.wav` is found), position MSE, jerk and acceleration.
//! * Over the set: FGD in raw space (z-normalised 13-joint upper-body windows), the Hellinger distance of
//!   the velocity histograms, L1div, jerk/acceleration mean ± std, length-weighted BC, MSE per emotion;
//!   with an [`Extractor`] (autoencoder or PCA), FGD in its latent space and the emotion accuracy of its
//!   classifier.
//!
//! [`html::render`] turns a [`Report`] into a self-contained page.

pub mod html;
pub mod svg;

use crate::beat::{beat_consistency, joint_speeds, mean_speeds, BeatParams, ZEGGS_UPPER_BODY};
use crate::diversity::L1Diversity;
use crate::emotion::{emotion_of_name, position_mse, PerEmotion};
use crate::extractor::{Extractor, ExtractorKind};
use crate::frechet::{frechet_distance_of_samples, Frechet};
use crate::histogram::{hellinger, Bins, Histogram};
use crate::positions::Positions;
use crate::smoothness::{average_acceleration, average_jerk, MeanStd};
use crate::take::{bvh_files, onset_times_s, read_speech, Take, ONSET_SAMPLE_RATE_HZ};
use crate::windows::{Normaliser, WindowSpec};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// What to compute and how.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReportConfig {
    pub beat: BeatParams,
    pub bins: Bins,
    pub window: WindowSpec,
    /// Where `<name>.wav` is looked for first (then the reference and generated folders).
    pub audio_dir: Option<PathBuf>,
    /// The mismatched-speech baseline: beat consistency is also computed against the take's onsets
    /// moved circularly by this fraction of its length (a motion that follows its speech scores lower
    /// there; one that ignores it scores the same).
    pub shift_fraction: f64,
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            beat: BeatParams::default(),
            bins: Bins::ZEGGS_CM,
            window: WindowSpec::GENEA_30,
            audio_dir: None,
            shift_fraction: 0.5,
        }
    }
}

/// One reference/generated pair.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PairMetrics {
    pub name: String,
    pub emotion: Option<String>,
    /// Frames compared (the shorter take), at `fps`.
    pub frames: usize,
    pub fps: f64,
    pub audio: Option<PathBuf>,
    pub bc_reference: Option<f64>,
    pub bc_generated: Option<f64>,
    /// BC against the time-shifted onsets (`ReportConfig::shift_fraction`).
    pub bc_reference_shifted: Option<f64>,
    pub bc_generated_shifted: Option<f64>,
    /// Mean squared position difference, squared length units (cm² for ZeroEGGS).
    pub mse: f64,
    pub jerk_reference: f64,
    pub jerk_generated: f64,
    pub acceleration_reference: f64,
    pub acceleration_generated: f64,
    /// For the beat timeline: onsets and the generated/reference beats of the right wrist, in seconds.
    pub timeline: Option<BeatTimeline>,
}

/// Beat events of one pair for plotting.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BeatTimeline {
    pub joint: String,
    pub onsets_s: Vec<f64>,
    pub reference_beats_s: Vec<f64>,
    pub generated_beats_s: Vec<f64>,
}

/// Set-level results.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    pub config: ReportConfig,
    pub pairs: Vec<PairMetrics>,
    /// Fréchet distance of raw-space windows (`None` if there are fewer than 2 windows a side).
    pub fgd_raw: Option<Frechet>,
    pub fgd_raw_windows: (usize, usize),
    /// Hellinger distance between the velocity histograms (0 = same distribution).
    pub hellinger_velocity: f64,
    pub velocity_histogram_reference: Vec<f64>,
    pub velocity_histogram_generated: Vec<f64>,
    pub l1div_reference: f64,
    pub l1div_generated: f64,
    pub jerk_reference: MeanStd,
    pub jerk_generated: MeanStd,
    pub acceleration_reference: MeanStd,
    pub acceleration_generated: MeanStd,
    /// Length-weighted mean BC over pairs with audio.
    pub bc_reference: Option<f64>,
    pub bc_generated: Option<f64>,
    /// The same against time-shifted onsets: the gap to the unshifted BC is what follows the speech.
    pub bc_reference_shifted: Option<f64>,
    pub bc_generated_shifted: Option<f64>,
    /// `(emotion, mean MSE, takes)`.
    pub mse_per_emotion: Vec<(String, f64, usize)>,
    /// Names present on only one side (not evaluated).
    pub unpaired: Vec<String>,
    /// Fréchet distance of the extractor's latent features (with `--extractor`).
    pub fgd_latent: Option<Frechet>,
    /// Emotion classification of windows by the extractor's classifier (with `--extractor`).
    pub emotion_accuracy: Option<EmotionAccuracy>,
    /// The extractor behind `fgd_latent`: `autoencoder` or `pca`, with its latent size and window.
    pub latent_extractor: Option<String>,
    /// The classifier behind `emotion_accuracy`: `softmax` or `naive-bayes`.
    pub emotion_classifier: Option<String>,
}

/// Fraction of windows of labelled takes that the classifier assigns to the take's emotion.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EmotionAccuracy {
    pub generated: f64,
    /// On the reference windows (the classifier's own training data when it was trained on them).
    pub reference: f64,
    pub windows: usize,
}

/// A take name with its reference and generated files.
pub type FilePair = (String, PathBuf, PathBuf);

/// Pairs `reference/X.bvh` with `generated/X.bvh`; names on one side only are returned separately.
pub fn pair_files(reference: &Path, generated: &Path) -> Result<(Vec<FilePair>, Vec<String>)> {
    let refs = bvh_files(reference)?;
    let gens = bvh_files(generated)?;
    let mut pairs = Vec::new();
    let mut unpaired = Vec::new();
    for (name, r) in &refs {
        match gens.iter().find(|(g, _)| g == name) {
            Some((_, g)) => pairs.push((name.clone(), r.clone(), g.clone())),
            None => unpaired.push(name.clone()),
        }
    }
    unpaired.extend(gens.iter().filter(|(g, _)| !refs.iter().any(|(r, _)| r == g)).map(|(g, _)| g.clone()));
    if pairs.is_empty() {
        return Err(Error::input(
            format!("{} and {}", reference.display(), generated.display()),
            format!(
                "no .bvh file names appear in both folders ({} reference, {} generated)",
                refs.len(),
                gens.len()
            ),
        ));
    }
    Ok((pairs, unpaired))
}

fn find_audio(name: &str, dirs: &[&Path]) -> Option<PathBuf> {
    dirs.iter().map(|d| d.join(format!("{name}.wav"))).find(|p| p.is_file())
}

/// Builds the report for two folders of BVH takes.
pub fn evaluate_dirs(
    reference: &Path,
    generated: &Path,
    config: &ReportConfig,
    extractor: Option<&Extractor>,
) -> Result<Report> {
    let (pairs, unpaired) = pair_files(reference, generated)?;
    let mut dirs: Vec<&Path> = config.audio_dir.iter().map(|p| p.as_path()).collect();
    dirs.extend([reference, generated]);
    let mut takes = Vec::with_capacity(pairs.len());
    for (name, r, g) in pairs {
        tracing::info!("evaluating {name}");
        let audio = find_audio(&name, &dirs);
        takes.push(PairInput { name, reference: Take::read_bvh(&r)?, generated: Take::read_bvh(&g)?, audio });
    }
    let mut report = evaluate(&takes, config, extractor)?;
    report.unpaired = unpaired;
    Ok(report)
}

/// One pair of loaded takes and the speech file, if any.
pub struct PairInput {
    pub name: String,
    pub reference: Take,
    pub generated: Take,
    pub audio: Option<PathBuf>,
}

/// Both takes cut to their common length; errors if skeletons or frame rates differ.
fn common(pair: &PairInput) -> Result<(Positions, Positions)> {
    let (r, g) = (&pair.reference, &pair.generated);
    if r.names != g.names {
        return Err(Error::input(&pair.name, "reference and generated skeletons have different joints"));
    }
    if (r.positions.fps - g.positions.fps).abs() > 1e-6 * r.positions.fps {
        return Err(Error::input(
            &pair.name,
            format!(
                "frame rates differ: {} vs {} fps (resample with `ohgesture bvh convert --fps`)",
                r.positions.fps, g.positions.fps
            ),
        ));
    }
    let frames = r.positions.frames.min(g.positions.frames);
    Ok((r.positions.slice_frames(0, frames)?, g.positions.slice_frames(0, frames)?))
}

/// Builds the report for loaded pairs.
pub fn evaluate(pairs: &[PairInput], config: &ReportConfig, extractor: Option<&Extractor>) -> Result<Report> {
    if pairs.is_empty() {
        return Err(Error::input("report", "no pairs to evaluate"));
    }
    let mut hist_r = Histogram::new(config.bins)?;
    let mut hist_g = Histogram::new(config.bins)?;
    let (mut l1_r, mut l1_g) = (L1Diversity::default(), L1Diversity::default());
    let mut per_emotion = PerEmotion::default();
    let mut metrics = Vec::new();
    let mut upper = Vec::new();
    for pair in pairs {
        let (r, g) = common(pair)?;
        hist_r.add_take(&r, 1)?;
        hist_g.add_take(&g, 1)?;
        l1_r.add(&r);
        l1_g.add(&g);
        let joints = crate::positions::joint_indices(&pair.reference.names, &ZEGGS_UPPER_BODY)?;
        let (ur, ug) = (r.select_joints(&joints)?, g.select_joints(&joints)?);
        let m = pair_metrics(pair, &r, &g, &ur, &ug, config)?;
        if let Some(e) = &m.emotion {
            per_emotion.add(e, m.mse);
        }
        metrics.push(m);
        upper.push((ur, ug));
    }
    let (fgd_raw, fgd_raw_windows) = raw_fgd(&upper, config.window)?;
    let (fgd_latent, emotion_accuracy) = match extractor {
        Some(ex) => latent_metrics(ex, pairs, &metrics)?,
        None => (None, None),
    };
    let stat = |f: &dyn Fn(&PairMetrics) -> f64| {
        MeanStd::of(&metrics.iter().map(f).collect::<Vec<_>>()).expect("at least one pair")
    };
    let weighted = |f: &dyn Fn(&PairMetrics) -> Option<f64>| {
        let (sum, w) = metrics
            .iter()
            .filter_map(|m| f(m).map(|v| (v * m.frames as f64, m.frames as f64)))
            .fold((0.0, 0.0), |(s, w), (v, n)| (s + v, w + n));
        (w > 0.0).then(|| sum / w)
    };
    Ok(Report {
        config: config.clone(),
        fgd_raw,
        fgd_raw_windows,
        hellinger_velocity: hellinger(&hist_r, &hist_g)?,
        velocity_histogram_reference: hist_r.normalised(),
        velocity_histogram_generated: hist_g.normalised(),
        l1div_reference: l1_r.value().unwrap_or(0.0),
        l1div_generated: l1_g.value().unwrap_or(0.0),
        jerk_reference: stat(&|m| m.jerk_reference),
        jerk_generated: stat(&|m| m.jerk_generated),
        acceleration_reference: stat(&|m| m.acceleration_reference),
        acceleration_generated: stat(&|m| m.acceleration_generated),
        bc_reference: weighted(&|m| m.bc_reference),
        bc_generated: weighted(&|m| m.bc_generated),
        bc_reference_shifted: weighted(&|m| m.bc_reference_shifted),
        bc_generated_shifted: weighted(&|m| m.bc_generated_shifted),
        mse_per_emotion: per_emotion.means(),
        unpaired: Vec::new(),
        fgd_latent,
        emotion_accuracy,
        latent_extractor: extractor.map(describe),
        emotion_classifier: extractor
            .and_then(|e| e.classifier.as_ref())
            .map(|c| c.kind().name().to_string()),
        pairs: metrics,
    })
}

fn pair_metrics(
    pair: &PairInput,
    r: &Positions,
    g: &Positions,
    ur: &Positions,
    ug: &Positions,
    config: &ReportConfig,
) -> Result<PairMetrics> {
    let mut m = PairMetrics {
        name: pair.name.clone(),
        emotion: emotion_of_name(&pair.name).map(str::to_string),
        frames: r.frames,
        fps: r.fps,
        audio: pair.audio.clone(),
        bc_reference: None,
        bc_generated: None,
        bc_reference_shifted: None,
        bc_generated_shifted: None,
        mse: position_mse(g, r)?,
        jerk_reference: average_jerk(r)?,
        jerk_generated: average_jerk(g)?,
        acceleration_reference: average_acceleration(r)?,
        acceleration_generated: average_acceleration(g)?,
        timeline: None,
    };
    if let Some(audio) = &pair.audio {
        let samples = read_speech(audio)?;
        let end = ((r.frames as f64 / r.fps) * ONSET_SAMPLE_RATE_HZ as f64) as usize;
        let onsets = onset_times_s(&samples, 0..end.min(samples.len()))?;
        // The reference take's mean speed normalises both (EMAGE uses one training-set mean for all).
        let mean = mean_speeds(&joint_speeds(ur)?, ur.joints);
        let bc = |p: &Positions, onsets: &[f64]| {
            beat_consistency(p, 0..p.frames, onsets, Some(&mean), &config.beat)
        };
        let (bc_r, bc_g) = (bc(ur, &onsets)?, bc(ug, &onsets)?);
        let shifted = shift_circularly(&onsets, r.frames as f64 / r.fps, config.shift_fraction);
        m.bc_reference_shifted = Some(bc(ur, &shifted)?.score);
        m.bc_generated_shifted = Some(bc(ug, &shifted)?.score);
        let wrist = ZEGGS_UPPER_BODY.iter().position(|j| *j == "RightHand").expect("listed joint");
        let seconds = |b: &[usize]| b.iter().map(|&f| f as f64 / r.fps).collect();
        m.timeline = Some(BeatTimeline {
            joint: ZEGGS_UPPER_BODY[wrist].to_string(),
            reference_beats_s: seconds(&bc_r.beats[wrist]),
            generated_beats_s: seconds(&bc_g.beats[wrist]),
            onsets_s: onsets,
        });
        m.bc_reference = Some(bc_r.score);
        m.bc_generated = Some(bc_g.score);
    }
    Ok(m)
}

/// Event times in `[0, duration_s)` moved later by `fraction` of the duration, wrapping around, sorted.
fn shift_circularly(times_s: &[f64], duration_s: f64, fraction: f64) -> Vec<f64> {
    let shift = duration_s * fraction;
    let mut out: Vec<f64> = times_s.iter().map(|t| (t + shift).rem_euclid(duration_s)).collect();
    out.sort_by(f64::total_cmp);
    out
}

/// Raw-space FGD over z-normalised windows (statistics of the reference takes).
fn raw_fgd(upper: &[(Positions, Positions)], spec: WindowSpec) -> Result<(Option<Frechet>, (usize, usize))> {
    let refs: Vec<&Positions> = upper.iter().map(|(r, _)| r).collect();
    let norm = Normaliser::fit(&refs)?;
    let (mut wr, mut wg) = (Vec::new(), Vec::new());
    for (r, g) in upper {
        wr.extend(norm.windows(r, spec)?);
        wg.extend(norm.windows(g, spec)?);
    }
    let dims = spec.frames * norm.mean.len();
    let (nr, ng) = (wr.len() / dims, wg.len() / dims);
    if nr < 2 || ng < 2 {
        tracing::warn!(
            "raw-space FGD skipped: {nr} reference and {ng} generated windows of {} frames",
            spec.frames
        );
        return Ok((None, (nr, ng)));
    }
    Ok((Some(frechet_distance_of_samples(&wr, nr, &wg, ng, dims)?), (nr, ng)))
}

/// Writes `report.json` and `report.html` into `dir` (created if missing), each atomically; returns both paths.
pub fn write_report(report: &Report, dir: &Path) -> Result<(PathBuf, PathBuf)> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.to_path_buf(), source })?;
    let json_path = dir.join("report.json");
    let json = serde_json::to_vec_pretty(report)
        .map_err(|e| Error::Numeric(format!("report is not representable as JSON: {e}")))?;
    fileio::write_atomic(&json_path, &json)?;
    let html_path = dir.join("report.html");
    fileio::write_atomic(&html_path, html::render(report).as_bytes())?;
    Ok((json_path, html_path))
}

/// `autoencoder, 32-d latent, 30-frame windows (stride 15) at 30 fps`.
fn describe(ex: &Extractor) -> String {
    let kind = match ex.kind() {
        ExtractorKind::Autoencoder => "autoencoder",
        ExtractorKind::Pca => "pca",
    };
    format!(
        "{kind}, {}-d latent, {}-frame windows (stride {}) at {} fps",
        ex.latent(),
        ex.window.frames,
        ex.window.stride,
        ex.fps
    )
}

/// Latent FGD and emotion accuracy with a fitted extractor (its own joints, fps and window).
fn latent_metrics(
    ex: &Extractor,
    pairs: &[PairInput],
    metrics: &[PairMetrics],
) -> Result<(Option<Frechet>, Option<EmotionAccuracy>)> {
    let names: Vec<&str> = ex.joints.iter().map(String::as_str).collect();
    let k = ex.latent();
    let (mut zr, mut zg) = (Vec::new(), Vec::new());
    let (mut hits_r, mut hits_g, mut windows) = (0usize, 0usize, 0usize);
    for (pair, m) in pairs.iter().zip(metrics) {
        let r = pair.reference.select(&names)?.slice_frames(0, m.frames)?;
        let g = pair.generated.select(&names)?.slice_frames(0, m.frames)?;
        let (a, b) = (ex.encode(&r)?, ex.encode(&g)?);
        if let (Some(c), Some(e)) = (&ex.classifier, &m.emotion) {
            hits_r += a.chunks_exact(k).filter(|z| c.predict(z) == e).count();
            hits_g += b.chunks_exact(k).filter(|z| c.predict(z) == e).count();
            windows += b.len() / k;
        }
        zr.extend(a);
        zg.extend(b);
    }
    let (nr, ng) = (zr.len() / k, zg.len() / k);
    let fgd = if nr >= 2 && ng >= 2 { Some(frechet_distance_of_samples(&zr, nr, &zg, ng, k)?) } else { None };
    let accuracy = (windows > 0).then(|| EmotionAccuracy {
        generated: hits_g as f64 / windows as f64,
        reference: hits_r as f64 / windows as f64,
        windows,
    });
    Ok((fgd, accuracy))
}
