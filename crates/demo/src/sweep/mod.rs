//! The quality-versus-cost table: held-out takes generated, each in its own emotion, at every point of
//! a grid of samplers, step counts, η and guidance γ, and each point scored as the demo scores its
//! renders (beat consistency and its gap over time-shifted speech, FGD, smoothness against the
//! reference, diversity, emotion accuracy) beside the seconds it took per 4 s of speech.

use anyhow::Context;
use diffusion::Sampler;
use eval::extractor::Extractor;
use eval::report::{evaluate, PairInput, ReportConfig};
use eval::take::Take;
use generate::pipeline::{Generator, OutputOptions, Settings, Speech};
use std::path::{Path, PathBuf};

pub mod report;

/// One sampler setting.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Point {
    /// `ddim` or `ddpm`.
    pub sampler: &'static str,
    pub steps: usize,
    /// DDIM's η (none for DDPM, whose noise is fixed).
    pub eta: Option<f64>,
    /// Classifier-free guidance γ (1: the conditional prediction alone, one pass per step).
    pub guidance: f32,
    /// Speech guidance γₛ (1: the paper's guidance; other values need a network that learnt the null
    /// speech).
    pub speech_guidance: f32,
}

impl Point {
    /// The point of `generate`'s default sampler (the one the sweep's pages mark).
    pub fn default_setting() -> Self {
        let own = Settings::default();
        Self {
            sampler: own.sampler.name(),
            steps: own.steps,
            eta: matches!(own.sampler, Sampler::Ddim { .. }).then(|| own.sampler.eta()),
            guidance: own.guidance,
            speech_guidance: own.speech_guidance,
        }
    }

    fn sampler_of(&self) -> Sampler {
        match self.eta {
            Some(eta) => Sampler::Ddim { eta },
            None => Sampler::Ddpm,
        }
    }

    /// `DDIM-50 η=0.5 γ=2.5`, and ` γₛ=2` where the speech guidance is not 1.
    pub fn label(&self) -> String {
        let eta = self.eta.map(|e| format!(" η={e}")).unwrap_or_default();
        let speech = Some(self.speech_guidance).filter(|&g| g != 1.0).map(|g| format!(" γₛ={g}"));
        let speech = speech.unwrap_or_default();
        format!("{}-{}{eta} γ={}{speech}", self.sampler.to_uppercase(), self.steps, self.guidance)
    }
}

/// The points to try: every DDIM step count with every η, every DDPM step count (η does not apply),
/// each with every γ.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub ddim_steps: Vec<usize>,
    pub ddpm_steps: Vec<usize>,
    pub etas: Vec<f64>,
    pub guidances: Vec<f32>,
    pub speech_guidances: Vec<f32>,
}

impl Default for Grid {
    /// DDIM 10/25/50/100 and DDPM 1000 (the paper's), η ∈ {0, 0.5, 1}, γ ∈ {1, 1.25, 1.5, 2, 2.5, 3}
    /// (1.25: `generate`'s default), γₛ = 1 (which every network takes).
    fn default() -> Self {
        Self {
            ddim_steps: vec![10, 25, 50, 100],
            ddpm_steps: vec![1000],
            etas: vec![0.0, 0.5, 1.0],
            guidances: vec![1.0, 1.25, 1.5, 2.0, 2.5, 3.0],
            speech_guidances: vec![1.0],
        }
    }
}

impl Grid {
    pub fn points(&self) -> Vec<Point> {
        let mut points = Vec::new();
        for &speech_guidance in &self.speech_guidances {
            for &guidance in &self.guidances {
                let point = |sampler, steps, eta| Point { sampler, steps, eta, guidance, speech_guidance };
                for &steps in &self.ddim_steps {
                    points.extend(self.etas.iter().map(|&eta| point("ddim", steps, Some(eta))));
                }
                points.extend(self.ddpm_steps.iter().map(|&steps| point("ddpm", steps, None)));
            }
        }
        points
    }
}

/// A point's scores over all the takes.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Row {
    #[serde(flatten)]
    pub point: Point,
    /// Beat consistency against the take's speech, and against the speech shifted by half its length.
    pub bc: Option<f64>,
    pub bc_shifted: Option<f64>,
    /// `bc − bc_shifted`: how much of the beat follows this speech rather than any speech.
    pub bc_gap: Option<f64>,
    /// FGD on the extractor's latent features (with an extractor) and on raw upper-body positions.
    pub fgd_latent: Option<f64>,
    pub fgd_raw: Option<f64>,
    /// Mean jerk and acceleration of the generated joints over the reference's (1: as smooth).
    pub jerk_ratio: f64,
    pub acceleration_ratio: f64,
    /// L1 diversity of the generated takes, and of the reference.
    pub l1div: f64,
    pub l1div_reference: f64,
    /// Fraction of generated windows the extractor's classifier gives the take's own emotion.
    pub emotion_accuracy: Option<f64>,
    /// Sampling time per 4 s of speech on this machine (all of its threads).
    pub seconds_per_4s: f64,
}

/// A held-out take, ready to generate and to compare with.
pub struct HeldOut {
    pub name: String,
    /// The emotion it is generated in: the one its name gives (ZeroEGGS naming), else neutral.
    pub emotion: String,
    pub speech: Speech,
    /// Word vectors on the motion frames, when the checkpoint reads text and a transcript is given.
    pub words: Option<Vec<f32>>,
    pub reference: Take,
    pub audio: PathBuf,
}

impl HeldOut {
    /// `dir/<name>.wav` and, when `vectors` are given, `dir/<name>.TextGrid` (a missing transcript
    /// leaves the text silent), prepared for `generator`; `reference` is the take to compare with.
    pub fn read(
        generator: &Generator,
        dir: &Path,
        name: &str,
        vectors: Option<&text::Vectors>,
        reference: Take,
    ) -> anyhow::Result<Self> {
        let audio = dir.join(format!("{name}.wav"));
        let (speech, words) = prepared_speech(generator, &audio, vectors)?;
        let emotion = eval::emotion::emotion_of_name(name).unwrap_or("neutral").to_string();
        Ok(Self { name: name.to_string(), emotion, speech, words, reference, audio })
    }

    /// Every `<name>.bvh` in `dir` with its `<name>.wav` beside it (a take without speech is skipped
    /// with a warning).
    pub fn all_in(
        dir: &Path,
        generator: &Generator,
        vectors: Option<&text::Vectors>,
    ) -> anyhow::Result<Vec<Self>> {
        let mut takes = Vec::new();
        for (name, bvh) in eval::take::bvh_files(dir)? {
            if !dir.join(format!("{name}.wav")).is_file() {
                tracing::warn!("{}: no {name}.wav beside it; left out of the sweep", bvh.display());
                continue;
            }
            takes.push(Self::read(generator, dir, &name, vectors, Take::read_bvh(&bvh)?)?);
        }
        anyhow::ensure!(!takes.is_empty(), "{}: no take with both NAME.bvh and NAME.wav", dir.display());
        Ok(takes)
    }
}

/// The speech features of `wav`, and the words of the `.TextGrid` beside it on the same frames when
/// the checkpoint reads text and `vectors` are given (none when the transcript is missing).
pub fn prepared_speech(
    generator: &Generator,
    wav: &Path,
    vectors: Option<&text::Vectors>,
) -> anyhow::Result<(Speech, Option<Vec<f32>>)> {
    let wave = audio::load(wav, &audio::LoadOptions::default())?;
    let speech = generator.encode_speech(&wave.samples)?;
    let textgrid = wav.with_extension("TextGrid");
    let words = match vectors {
        Some(vectors) if generator.config().variant.has_text() && textgrid.is_file() => {
            let transcript = text::read_transcript(&textgrid, &text::ReadOptions::default())?;
            Some(generator.align_words(&transcript, vectors, speech.frames)?)
        }
        _ => None,
    };
    Ok((speech, words))
}

/// What every point shares: the network, the takes, the judge and the seed.
pub struct Sweep<'a> {
    pub generator: &'a Generator,
    pub takes: &'a [HeldOut],
    pub extractor: Option<&'a Extractor>,
    pub seed: u64,
    /// The first window from the masked seed (as the demo generates), not the mean pose.
    pub masked_first_seed: bool,
}

impl Sweep<'_> {
    /// Every point's row in order, counted on `bar`.
    pub fn rows(&self, points: &[Point], bar: &indicatif::ProgressBar) -> anyhow::Result<Vec<Row>> {
        bar.set_length(points.len() as u64);
        let rows = points.iter().map(|&point| {
            bar.set_message(point.label());
            let row = self.row(point);
            bar.inc(1);
            row
        });
        rows.collect()
    }

    /// Generates every take at `point` and scores them.
    pub fn row(&self, point: Point) -> anyhow::Result<Row> {
        let mut pairs = Vec::with_capacity(self.takes.len());
        let (mut sampling_s, mut speech_s) = (0.0, 0.0);
        let fps = self.generator.config().fps;
        for take in self.takes {
            let settings = Settings {
                emotion: take.emotion.clone(),
                steps: point.steps,
                seed: self.seed,
                masked_first_seed: self.masked_first_seed,
                sampler: point.sampler_of(),
                guidance: point.guidance,
                speech_guidance: point.speech_guidance,
                ..Settings::default()
            };
            let generated =
                self.generator.generate(&take.speech, take.words.as_deref(), &settings, |_| {})?;
            let bvh = self.generator.to_bvh(&generated.normalised, &OutputOptions::default())?;
            // Scored as written: the BVH's text rounds every channel, and the figures are those of
            // `ohgesture eval` on the files that `generate` would write.
            let bvh = motion::Bvh::parse(&bvh.to_string(), &take.name, motion::ReadOptions::default())?;
            (sampling_s, speech_s) =
                (sampling_s + generated.sampling_s, speech_s + take.speech.frames as f64 / fps);
            pairs.push(PairInput {
                name: take.name.clone(),
                reference: take.reference.clone(),
                generated: Take::from_bvh(&bvh)?,
                audio: Some(take.audio.clone()),
            });
        }
        let report = evaluate(&pairs, &ReportConfig::default(), self.extractor)
            .with_context(|| format!("scoring {}", point.label()))?;
        let gap = report.bc_generated.zip(report.bc_generated_shifted).map(|(a, b)| a - b);
        Ok(Row {
            point,
            bc: report.bc_generated,
            bc_shifted: report.bc_generated_shifted,
            bc_gap: gap,
            fgd_latent: report.fgd_latent.map(|f| f.distance),
            fgd_raw: report.fgd_raw.map(|f| f.distance),
            jerk_ratio: report.jerk_generated.mean / report.jerk_reference.mean,
            acceleration_ratio: report.acceleration_generated.mean / report.acceleration_reference.mean,
            l1div: report.l1div_generated,
            l1div_reference: report.l1div_reference,
            emotion_accuracy: report.emotion_accuracy.map(|a| a.generated),
            seconds_per_4s: sampling_s / (speech_s / 4.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_grid_has_every_ddim_eta_and_one_ddpm_per_guidance() {
        let points = Grid::default().points();
        assert_eq!(points.len(), 6 * (4 * 3 + 1));
        let ddpm: Vec<_> = points.iter().filter(|p| p.sampler == "ddpm").collect();
        assert_eq!(ddpm.len(), 6);
        let chosen = generate::pipeline::Settings::default();
        let chosen = (chosen.sampler, chosen.steps, chosen.guidance);
        assert!(
            points.iter().any(|p| (p.sampler_of(), p.steps, p.guidance) == chosen),
            "generate's default is a point of the grid"
        );
        assert!(ddpm.iter().all(|p| p.eta.is_none() && p.steps == 1000 && p.sampler_of() == Sampler::Ddpm));
        let paper = Point { sampler: "ddim", steps: 50, eta: Some(0.5), guidance: 2.5, speech_guidance: 1.0 };
        assert!(points.contains(&paper));
        assert_eq!(paper.sampler_of(), Sampler::Ddim { eta: 0.5 });
        assert_eq!(paper.label(), "DDIM-50 η=0.5 γ=2.5");
        assert_eq!(ddpm[0].label(), "DDPM-1000 γ=1");
        let speech = Grid { speech_guidances: vec![1.0, 2.0], ..Grid::default() }.points();
        assert_eq!(speech.len(), 2 * points.len());
        assert_eq!(speech[points.len()].label(), "DDIM-10 η=0 γ=1 γₛ=2");
    }
}
