//! The whole system on the built-in synthetic corpus, with no downloads: corpus → prepare → train →
//! generate held-out speech in all six emotions → evaluate → files to look at. `ohgesture demo` is
//! [`run`] with a terminal [`Observer`].
//!
//! ```no_run
//! struct Quiet;
//! impl demo::Observer for Quiet {
//!     fn stage(&mut self, _n: usize, _name: &str) {}
//!     fn bar(&mut self, _unit: &str) -> indicatif::ProgressBar {
//!         indicatif::ProgressBar::hidden()
//!     }
//! }
//! let options = demo::Options { quick: true, ..demo::Options::new("ohgesture-demo".into()) };
//! let outcome = demo::run(&options, &mut Quiet)?;
//! println!("emotion accuracy {:.3}", outcome.figures.accuracy);
//! # anyhow::Ok(())
//! ```

mod figures;
mod layout;
mod plan;
mod render;
pub mod sweep;

pub use figures::Figures;
pub use layout::Layout;

use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// The output folder.
    pub output: PathBuf,
    /// Most training time, minutes: training stops after [`TRAIN_STEPS`] or this, whichever comes first.
    pub minutes: f64,
    /// Seed of the corpus, the training and the sampling.
    pub seed: u64,
    /// A reduced run of seconds (a tiny corpus and network) that checks the plumbing, not the learning.
    pub quick: bool,
}

impl Options {
    /// The full demo into `output`: 8 minutes at most, seed 0.
    pub fn new(output: PathBuf) -> Self {
        Self { output, minutes: 8.0, seed: 0, quick: false }
    }
}

pub use plan::TRAIN_STEPS;

/// The stages [`run`] announces, in order.
pub const STAGES: [&str; 5] =
    ["synthetic corpus", "prepare", "train", "generate the held-out speech in every emotion", "evaluate"];

/// How a caller watches a run.
pub trait Observer {
    /// Stage `n` (1-based) of [`STAGES`], named `name`, begins.
    fn stage(&mut self, n: usize, name: &str);
    /// A progress bar counting `unit`s; its length is set by the stage that draws it.
    fn bar(&mut self, unit: &str) -> indicatif::ProgressBar;
}

/// What a run made and measured.
pub struct Outcome {
    pub layout: Layout,
    pub corpus: corpus::Summary,
    pub prepared: data::Report,
    pub trained: train::Summary,
    pub figures: Figures,
    /// The held-out take that `viewer.html` shows: (stem, emotion).
    pub shown: (String, String),
    pub seconds: f64,
}

impl Outcome {
    /// The figures of the run (`report.json`'s `demo` member).
    pub fn summary_json(&self) -> serde_json::Value {
        serde_json::json!({
            "corpus": self.corpus,
            "prepare": { "train_windows": self.prepared.train.windows, "valid_windows": self.prepared.valid.windows },
            "train": { "steps": self.trained.step, "loss": self.trained.loss, "valid_loss": self.trained.valid_loss },
            "emotion_accuracy_all_emotions": self.figures.accuracy,
            "emotion_accuracy_own_emotion": self.figures.own_emotion_accuracy(),
            "seconds": self.seconds,
        })
    }
}

/// Runs the demo into `options.output`, telling `observer` where it is. It writes `corpus/`,
/// `dataset/`, `train.toml`, `run/` (a checkpoint), `emotions/`, `generated/` (BVH and glTF), `reference/`,
/// `report/report.{json,html}` and `viewer.html`.
pub fn run(options: &Options, observer: &mut dyn Observer) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let plan = plan::Plan::new(options);
    let out = Layout { root: options.output.clone() };
    std::fs::create_dir_all(&out.root).with_context(|| format!("creating {}", out.root.display()))?;
    observer.stage(1, STAGES[0]);
    let bar = observer.bar("takes");
    let corpus = corpus::write(&plan.corpus, &out.dir("corpus"), &bar)?;
    bar.finish_and_clear();

    observer.stage(2, STAGES[1]);
    let mut prepare = data::PrepareOptions::new(out.dir("corpus"), out.dir("dataset"));
    let vectors = data::TextVectors::open(&out.dir("corpus").join(corpus::layout::VECTORS_VEC))?;
    prepare.features.vectors = Some(vectors.clone());
    prepare.progress = true;
    let prepared = data::prepare(&prepare)?;

    observer.stage(3, STAGES[2]);
    let trained = plan.train(&out, &observer.bar("training"))?;

    observer.stage(4, STAGES[3]);
    let held_out = held_out_takes(&out.dir("dataset"))?;
    let generator = generate::pipeline::Generator::load(&out.dir("run"), None, None)?;
    for (stem, _) in &held_out {
        render::every_emotion(&generator, &vectors.vectors, &out, stem, plan.sampler_steps, options.seed)?;
    }

    observer.stage(5, STAGES[4]);
    let figures = figures::evaluate(&out, &held_out, &plan.extractor, &observer.bar("autoencoder epochs"))?;
    let shown = held_out[0].clone();
    render::viewer_page(&out, &shown)?;
    let seconds = started.elapsed().as_secs_f64();
    let outcome = Outcome { layout: out, corpus, prepared, trained, figures, shown, seconds };
    outcome.write_report()?;
    Ok(outcome)
}

impl Outcome {
    /// `report/report.json` (the figures of [`Outcome::summary_json`] and the evaluation report) and
    /// `report/report.html`.
    fn write_report(&self) -> anyhow::Result<()> {
        let dir = self.layout.dir("report");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let report = &self.figures.report;
        let json = serde_json::json!({ "demo": self.summary_json(), "report": report });
        fileio::write_atomic(&dir.join("report.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
        fileio::write_atomic(&dir.join("report.html"), eval::report::html::render(report).as_bytes())?;
        Ok(())
    }
}

/// The quality-versus-cost table of a finished demo in `out`: its held-out takes (`reference/`)
/// generated by its network at every point of `grid`, judged by its extractor, written as
/// `report/sweep.{json,md,html}` with the demo's own setting (`generate`'s default) marked.
pub fn sweep(
    out: &Layout,
    seed: u64,
    grid: &sweep::Grid,
    bar: &indicatif::ProgressBar,
) -> anyhow::Result<Vec<sweep::Row>> {
    let generator = generate::pipeline::Generator::load(&out.dir("run"), None, None)?;
    let vectors = data::TextVectors::open(&out.dir("corpus").join(corpus::layout::VECTORS_VEC))?;
    let takes = sweep::HeldOut::all_in(&out.dir("reference"), &generator, Some(&vectors.vectors))?;
    let extractor = eval::extractor::Extractor::load(&out.extractor())?;
    let judge = sweep::Sweep {
        generator: &generator,
        takes: &takes,
        extractor: Some(&extractor),
        seed,
        masked_first_seed: true,
    };
    let rows = judge.rows(&grid.points(), bar)?;
    sweep::report::write(&rows, Some(&sweep::Point::default_setting()), &out.dir("report"))?;
    Ok(rows)
}

/// The takes `prepare` put in the validation split (never trained on): (stem, emotion).
fn held_out_takes(dataset: &std::path::Path) -> anyhow::Result<Vec<(String, String)>> {
    let dataset = data::Dataset::open(dataset)?;
    let emotions = &dataset.info().emotions;
    let takes: Vec<_> =
        dataset.clips(data::Split::Valid).map(|c| (c.name.clone(), emotions[c.emotion].clone())).collect();
    anyhow::ensure!(!takes.is_empty(), "{}: no validation takes to generate", dataset.dir().display());
    Ok(takes)
}
