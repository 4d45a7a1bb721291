//! `ohgesture demo`: the whole system on the built-in synthetic corpus, with no downloads: corpus →
//! prepare → train → generate held-out speech in all six emotions → evaluate → files to look at.

use super::train::{train_dataset, TrainArgs};
use anyhow::Context;
use clap::Args;
use data::{PrepareOptions, TextVectors};
use eval::extractor::Extractor;
use eval::report::{evaluate_dirs, html, ReportConfig};
use generate::pipeline::{Generator, OutputOptions, Settings};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// The options of `ohgesture demo` (its description is the `after_help` text).
#[derive(Args)]
#[command(after_help = "Builds a synthetic corpus whose speech-to-gesture relation is known (beats on
stressed syllables, posture and tempo by emotion), prepares it, trains a small model of the real
architecture on the CPU, generates the held-out speech in all six emotions, evaluates the result and
writes BVH, WAV and report.html into the output folder, and prints the `ohgesture view` command that
shows a generated take beside its reference in the browser.

Examples:
  ohgesture demo
  ohgesture demo -o /tmp/demo --minutes 10")]
pub struct DemoArgs {
    /// The output folder.
    #[arg(short, long, default_value = "ohgesture-demo")]
    output: PathBuf,
    /// Most training time, minutes: training stops after 2000 steps or this, whichever comes first (the
    /// rest of the demo takes about a minute).
    #[arg(long, default_value_t = 8.0)]
    minutes: f64,
    /// Seed of the corpus, the training and the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A reduced demo of seconds (a tiny corpus and network) that checks the plumbing, not the learning.
    #[arg(long)]
    quick: bool,
    /// Print the figures as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// The demo's sampler: DDIM with η = 0.5. A network trained for minutes predicts a blurred x̂0 from
/// heavy noise; the deterministic path (η = 0) keeps that blur and the motion freezes, while the noise
/// η > 0 puts back at every step lets the later, low-noise steps restore the gestures (η = 1 is as
/// lively but more jittery).
const SAMPLER: diffusion::Sampler = diffusion::Sampler::Ddim { eta: 0.5 };
/// Classifier-free guidance γ (OHGesture's x̂0 = γ·G(c) + (1 − γ)·G(c∅)): 2.5 strengthens the emotion
/// (on seed 0: accuracy 0.65 at γ = 2, 0.83 at 2.5, 0.86 at 3, where the beat gap narrows).
const GUIDANCE: f32 = 2.5;
/// Optimiser steps: a fixed count, so that every machine that finishes them within `--minutes`
/// trains the same network (training is deterministic whatever the thread count). About 5.7 minutes
/// on a 2-core machine.
const TRAIN_STEPS: u64 = 2000;

/// Sizes of one demo run.
struct Plan {
    corpus: corpus::CorpusConfig,
    train: train::TrainConfig,
    minutes: Option<f64>,
    sampler_steps: usize,
}

impl Plan {
    fn new(args: &DemoArgs) -> Self {
        let mut train = train::TrainConfig::default();
        // A small network of the real architecture (attention over time, text added to audio), and a
        // learning rate for minutes rather than the peers' weeks (3e-5).
        let net = &mut train.model.network;
        (net.latent, net.layers, net.heads, net.ff, net.local_heads) = (128, 2, 4, 256, 4);
        (net.style_latent, net.audio_latent) = (32, 32);
        // Seed dropout at one half (the peers: 0.1) teaches the network to take the posture from the
        // emotion when the seed is masked, as the first window is (`masked_first_seed`).
        (train.lr, train.batch, train.seed, train.cond_mask_prob) = (5e-4, 32, args.seed, 0.5);
        (train.checkpoint_every, train.keep_last, train.valid_every, train.valid_windows) = (250, 2, 100, 64);
        train.steps = TRAIN_STEPS;
        // Independent voices: the emotion label is the only cue to the gesture style, so the model
        // must learn to follow it (with matching voices it could read the emotion off the prosody).
        let mut corpus =
            corpus::CorpusConfig { seed: args.seed, independent_voices: true, ..Default::default() };
        let mut plan = Plan {
            corpus: corpus.clone(),
            train,
            minutes: Some(args.minutes),
            sampler_steps: Settings::default().steps,
        };
        if args.quick {
            (corpus.takes_per_emotion, corpus.take_seconds) = (2, 6.0);
            let net = &mut plan.train.model.network;
            (net.latent, net.layers, net.heads, net.ff, net.local_heads) = (32, 1, 2, 64, 2);
            (net.style_latent, net.audio_latent) = (8, 8);
            (plan.train.steps, plan.train.batch, plan.train.checkpoint_every) = (8, 4, 4);
            (plan.train.valid_every, plan.train.valid_windows) = (4, 4);
            (plan.minutes, plan.sampler_steps, plan.corpus) = (None, 4, corpus);
        }
        plan
    }
}

/// Where the demo writes.
struct Layout {
    root: PathBuf,
}

impl Layout {
    fn dir(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// `<dir>/<stem>.<ext>`: one take's file in one of the folders.
    fn take(&self, dir: &str, stem: &str, ext: &str) -> PathBuf {
        self.dir(dir).join(format!("{stem}.{ext}"))
    }
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let plan = Plan::new(&args);
    let out = Layout { root: args.output.clone() };
    std::fs::create_dir_all(&out.root).with_context(|| format!("creating {}", out.root.display()))?;
    step(1, "synthetic corpus");
    let bar = crate::progress::bar(0, "takes");
    let corpus = corpus::write(&plan.corpus, &out.dir("corpus"), &bar)?;
    bar.finish_and_clear();
    step(2, "prepare");
    let mut prepare = PrepareOptions::new(out.dir("corpus"), out.dir("dataset"));
    let vectors = TextVectors::open(&out.dir("corpus").join(corpus::layout::VECTORS_VEC))?;
    prepare.features.vectors = Some(vectors.clone());
    prepare.progress = true;
    let prepared = data::prepare(&prepare)?;
    step(3, "train");
    let train_toml = out.root.join("train.toml");
    fileio::write_atomic(&train_toml, plan.train.to_toml().as_bytes())?;
    let run_dir = out.dir("run");
    let train_args = TrainArgs {
        data: out.dir("dataset"),
        config: Some(train_toml),
        output: run_dir.clone(),
        resume: false,
        init: None,
        steps: None,
        minutes: plan.minutes,
        device: super::train::Devices(vec![model::DeviceSpec::Cpu]),
        json: false,
    };
    let _ = std::fs::remove_dir_all(&run_dir);
    let trained = train_dataset(&train_args, &Arc::new(AtomicBool::new(false)), None)?;
    step(4, "generate the held-out speech in every emotion");
    let held_out = held_out_takes(&out.dir("dataset"))?;
    let generator = Generator::load(&run_dir, None, None)?;
    for (stem, _) in &held_out {
        render(&generator, &vectors.vectors, &out, stem, plan.sampler_steps, args.seed)?;
    }
    step(5, "evaluate");
    let figures = evaluate(&out, &held_out)?;
    let report_dir = out.dir("report");
    let report = &figures.report;
    let json = serde_json::json!({
        "demo": {
            "corpus": corpus,
            "prepare": { "train_windows": prepared.train.windows, "valid_windows": prepared.valid.windows },
            "train": { "steps": trained.step, "loss": trained.loss, "valid_loss": trained.valid_loss },
            "emotion_accuracy_all_emotions": figures.accuracy,
            "seconds": started.elapsed().as_secs_f64(),
        },
        "report": report,
    });
    std::fs::create_dir_all(&report_dir)?;
    fileio::write_atomic(&report_dir.join("report.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    fileio::write_atomic(&report_dir.join("report.html"), html::render(report).as_bytes())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json["demo"])?);
    }
    write_viewer_page(&out, &held_out[0])?;
    print_summary(&out, &figures, &held_out[0].0, started);
    Ok(())
}

fn step(n: usize, what: &str) {
    eprintln!("[{n}/5] {what}");
}

/// The takes `prepare` put in the validation split (never trained on): (stem, emotion).
fn held_out_takes(dataset: &Path) -> anyhow::Result<Vec<(String, String)>> {
    let dataset = data::Dataset::open(dataset)?;
    let emotions = &dataset.info().emotions;
    let takes: Vec<_> =
        dataset.clips(data::Split::Valid).map(|c| (c.name.clone(), emotions[c.emotion].clone())).collect();
    anyhow::ensure!(!takes.is_empty(), "{}: no validation takes to generate", dataset.dir().display());
    Ok(takes)
}

/// One held-out take's speech in each emotion: `emotions/<Emotion>_from_<stem>.bvh`, and in its own
/// emotion as `generated/<stem>.bvh` beside `reference/<stem>.{bvh,wav}`.
fn render(
    generator: &Generator,
    vectors: &text::Vectors,
    out: &Layout,
    stem: &str,
    steps: usize,
    seed: u64,
) -> anyhow::Result<()> {
    let wav = out.take("corpus", stem, "wav");
    let wave = audio::load(&wav, &audio::LoadOptions::default())?;
    let speech = generator.encode_speech(&wave.samples)?;
    let transcript =
        text::read_transcript(&out.take("corpus", stem, "TextGrid"), &text::ReadOptions::default())?;
    let words = generator.align_words(&transcript, vectors, speech.frames)?;
    let own = eval::emotion::emotion_of_name(stem).context("a corpus take names its emotion")?;
    for dir in ["emotions", "generated", "reference"] {
        std::fs::create_dir_all(out.dir(dir))?;
    }
    for emotion in model::EMOTIONS {
        let settings = Settings {
            emotion: emotion.to_string(),
            steps,
            seed,
            masked_first_seed: true,
            sampler: SAMPLER,
            guidance: GUIDANCE,
            ..Settings::default()
        };
        let generated = generator.generate(&speech, Some(&words), &settings, |_| {})?;
        let bvh = generator.to_bvh(&generated.normalised, &OutputOptions::default())?;
        let text = bvh.to_string();
        fileio::write_atomic(
            &out.dir("emotions").join(format!("{emotion}_from_{stem}.bvh")),
            text.as_bytes(),
        )?;
        if emotion == own {
            fileio::write_atomic(&out.take("generated", stem, "bvh"), text.as_bytes())?;
        }
    }
    std::fs::copy(out.take("corpus", stem, "bvh"), out.take("reference", stem, "bvh"))?;
    std::fs::copy(&wav, out.take("reference", stem, "wav"))?;
    Ok(())
}

/// The evaluation report of the held-out takes and the emotion accuracy over every emotion rendering.
struct Figures {
    report: eval::report::Report,
    /// Fraction of windows of `emotions/*.bvh` that the classifier (trained on the corpus's training
    /// takes) assigns to the emotion asked for.
    accuracy: f64,
}

fn evaluate(out: &Layout, held_out: &[(String, String)]) -> anyhow::Result<Figures> {
    let extractor = training_extractor(&out.dir("corpus"), held_out)?;
    let config = ReportConfig { audio_dir: Some(out.dir("reference")), ..ReportConfig::default() };
    let report = evaluate_dirs(&out.dir("reference"), &out.dir("generated"), &config, Some(&extractor))?;
    let (mut hits, mut windows) = (0, 0);
    let classifier = extractor.classifier.as_ref().context("the extractor has a classifier")?;
    for (stem, _) in held_out {
        for emotion in model::EMOTIONS {
            let path = out.dir("emotions").join(format!("{emotion}_from_{stem}.bvh"));
            let take = eval::take::Take::read_bvh(&path)?.select(&eval::beat::ZEGGS_UPPER_BODY)?;
            let z = extractor.encode(&take)?;
            let k = extractor.latent();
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

/// `viewer.html`: the first held-out take, generated beside its reference with the speech, in one file.
fn write_viewer_page(out: &Layout, (stem, emotion): &(String, String)) -> anyhow::Result<()> {
    let file = |dir: &str, ext: &str| out.take(dir, stem, ext);
    let (motion, reference, speech) =
        (file("generated", "bvh"), file("reference", "bvh"), file("reference", "wav"));
    let files =
        serve::ViewFiles::read(&motion, Some(&reference), Some(&speech), Some(emotion.to_lowercase()))?;
    fileio::write_atomic(&out.root.join("viewer.html"), files.standalone_html().as_bytes())?;
    Ok(())
}

fn print_summary(out: &Layout, f: &Figures, shown: &str, started: Instant) {
    let r = &f.report;
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}"));
    eprintln!(
        "\ndone in {:.0} s. What the model learned (held-out speech):",
        started.elapsed().as_secs_f64()
    );
    eprintln!("  emotion accuracy, every take in every emotion: {:.3} (chance 0.167)", f.accuracy);
    eprintln!(
        "  beat consistency: generated {} vs time-shifted speech {} (reference {} vs {})",
        opt(r.bc_generated),
        opt(r.bc_generated_shifted),
        opt(r.bc_reference),
        opt(r.bc_reference_shifted)
    );
    eprintln!("  FGD (raw space): {}", opt(r.fgd_raw.as_ref().map(|f| f.distance)));
    eprintln!("files:");
    for (what, path) in [
        ("report", out.dir("report").join("report.html")),
        ("generated BVH", out.dir("generated")),
        ("every emotion", out.dir("emotions")),
        ("reference BVH + WAV", out.dir("reference")),
        ("model (a checkpoint)", out.dir("run")),
        ("viewer page", out.root.join("viewer.html")),
    ] {
        eprintln!("  {what:22} {}", path.display());
    }
    let file = |dir: &str, ext: &str| out.take(dir, shown, ext).display().to_string();
    eprintln!(
        "watch it: open {} in a browser, or\n  ohgesture view {} --audio {} --compare {}",
        out.root.join("viewer.html").display(),
        file("generated", "bvh"),
        file("reference", "wav"),
        file("reference", "bvh")
    );
}
