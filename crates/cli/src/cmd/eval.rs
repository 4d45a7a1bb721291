//! `ohgesture eval`: metrics and a report for generated motion against reference motion, and the
//! Fréchet distance of two feature sets.

use anyhow::{bail, Context};
use clap::{Args as ClapArgs, Subcommand, ValueEnum};
use demo::sweep::Grid;
use eval::autoencoder::TrainOptions;
use eval::classifier::ClassifierKind;
use eval::extractor::{Embedding, Extractor, ExtractorConfig, ExtractorKind};
use eval::report::{evaluate_dirs, write_report, ReportConfig};
use eval::windows::WindowSpec;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// Evaluate generated motion against reference motion (pairs BVH files by name).
///
/// Example: ohgesture eval --reference data/test --generated out/ -o report
#[derive(ClapArgs)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// Folder of reference takes (`NAME.bvh`, speech as `NAME.wav` beside them).
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Folder of generated takes, named like the reference ones.
    #[arg(long)]
    generated: Option<PathBuf>,
    /// Output folder for report.json and report.html.
    #[arg(short, long, default_value = "report")]
    output: PathBuf,
    /// Folder searched first for `NAME.wav` (then the reference and generated folders).
    #[arg(long)]
    audio: Option<PathBuf>,
    /// Raw-space FGD window length in frames.
    #[arg(long, default_value_t = WindowSpec::GENEA_30.frames)]
    window: usize,
    /// Raw-space FGD window stride in frames.
    #[arg(long, default_value_t = WindowSpec::GENEA_30.stride)]
    stride: usize,
    /// A feature extractor checkpoint (from `eval train-extractor`): adds latent FGD and emotion accuracy.
    #[arg(long)]
    extractor: Option<PathBuf>,
    /// Print the report JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Fréchet distance between two feature sets (rows are samples), e.g. FGD of extractor features.
    ///
    /// Example: ohgesture eval frechet real.npy generated.npy --json
    Frechet {
        /// First feature set: a 2-d .npy (samples × dims), any numeric dtype.
        a: PathBuf,
        /// Second feature set with the same number of columns.
        b: PathBuf,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Fit the FGD feature extractor (and emotion classifier) to reference takes; writes a safetensors
    /// checkpoint (weights, window, stride, fps, joint names, normalisation, classifier).
    ///
    /// Example: ohgesture eval train-extractor --reference data/train -o extractor.safetensors --epochs 50
    TrainExtractor(TrainExtractorArgs),
    /// The quality-versus-cost table: every reference take generated in its own emotion at every
    /// sampler setting of a grid, scored (BC and its gap over shifted speech, FGD, jerk and acceleration
    /// against the reference, L1div, emotion accuracy) beside the seconds per 4 s of speech. Writes
    /// sweep.json, sweep.md and sweep.html.
    ///
    /// Example: ohgesture eval sweep --checkpoint demo/run --reference demo/reference
    ///   --vectors demo/corpus/vectors.vec --extractor demo/report/extractor.safetensors -o sweep
    Sweep(Box<SweepArgs>),
}

#[derive(ClapArgs)]
struct SweepArgs {
    #[command(flatten)]
    checkpoint: super::checkpoint::CheckpointArgs,
    /// Folder of held-out takes: `NAME.bvh` (the reference), `NAME.wav` (the speech) and, for
    /// text-conditioned checkpoints, `NAME.TextGrid`; the emotion comes from the name (ZeroEGGS naming).
    #[arg(long)]
    reference: PathBuf,
    /// Word vectors for the transcripts.
    #[arg(long)]
    vectors: Option<PathBuf>,
    /// A feature extractor checkpoint (from `eval train-extractor`): adds latent FGD and emotion accuracy.
    #[arg(long)]
    extractor: Option<PathBuf>,
    /// DDIM step counts. Every list left out is the demo's grid (`demo::sweep::Grid::default`).
    #[arg(long, value_delimiter = ',', default_values_t = Grid::default().ddim_steps)]
    ddim_steps: Vec<usize>,
    /// DDPM step counts (1000 is the paper's sampler).
    #[arg(long, value_delimiter = ',', default_values_t = Grid::default().ddpm_steps)]
    ddpm_steps: Vec<usize>,
    /// Leave DDPM out (its 1000 steps cost as much as the rest of the grid).
    #[arg(long)]
    no_ddpm: bool,
    /// DDIM η values.
    #[arg(long, value_delimiter = ',', default_values_t = Grid::default().etas)]
    eta: Vec<f64>,
    /// Guidance γ values.
    #[arg(long, value_delimiter = ',', default_values_t = Grid::default().guidances)]
    guidance: Vec<f32>,
    /// Speech guidance γₛ values (other than 1 only for a checkpoint trained with the null speech).
    #[arg(long, value_delimiter = ',', default_values_t = Grid::default().speech_guidances)]
    speech_guidance: Vec<f32>,
    /// Random seed of every generation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start from the masked seed (as the demo does) instead of the mean pose.
    #[arg(long)]
    masked_first_seed: bool,
    /// Output folder.
    #[arg(short, long, default_value = "sweep")]
    output: PathBuf,
}

#[derive(ClapArgs)]
struct TrainExtractorArgs {
    /// Folder of reference `.bvh` takes (emotion from names like `001_Neutral_0_x_1_0.bvh`).
    #[arg(long)]
    reference: PathBuf,
    /// Checkpoint to write (safetensors).
    #[arg(short, long)]
    output: PathBuf,
    /// Extractor: the GENEA convolutional autoencoder, or PCA (no training).
    #[arg(long, value_enum, default_value_t = Kind::Autoencoder)]
    kind: Kind,
    /// Emotion classifier trained on the latent features.
    #[arg(long, value_enum, default_value_t = ClassifierChoice::Softmax)]
    classifier: ClassifierChoice,
    /// Latent size.
    #[arg(long, default_value_t = 32)]
    latent: usize,
    /// Window length in frames (the autoencoder needs at least 12).
    #[arg(long, default_value_t = WindowSpec::GENEA_30.frames)]
    window: usize,
    /// Window stride in frames.
    #[arg(long, default_value_t = WindowSpec::GENEA_30.stride)]
    stride: usize,
    /// Autoencoder training epochs.
    #[arg(long, default_value_t = TrainOptions::default().epochs)]
    epochs: usize,
    /// Autoencoder batch size.
    #[arg(long, default_value_t = TrainOptions::default().batch)]
    batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    lr: f32,
    /// Seed of the initialisation, batch order and classifier.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    Autoencoder,
    Pca,
}

#[derive(Clone, Copy, ValueEnum)]
enum ClassifierChoice {
    Softmax,
    NaiveBayes,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Some(Command::Frechet { a, b, json }) => frechet(&a, &b, json),
        Some(Command::TrainExtractor(a)) => train_extractor(&a),
        Some(Command::Sweep(a)) => sweep(&a),
        None => report(args),
    }
}

fn sweep(a: &SweepArgs) -> anyhow::Result<()> {
    if let Some(eta) = a.eta.iter().find(|e| !(0.0..=1.0).contains(*e)) {
        bail!("--eta {eta}: DDIM's η lies in 0..=1");
    }
    if a.ddim_steps.iter().chain(&a.ddpm_steps).any(|&s| s == 0) {
        bail!("--ddim-steps and --ddpm-steps: a step count must be at least 1");
    }
    let grid = Grid {
        ddim_steps: a.ddim_steps.clone(),
        ddpm_steps: if a.no_ddpm { Vec::new() } else { a.ddpm_steps.clone() },
        etas: a.eta.clone(),
        guidances: a.guidance.clone(),
        speech_guidances: a.speech_guidance.clone(),
    };
    let points = grid.points();
    if points.is_empty() {
        bail!("the grid is empty: give at least one step count, one --guidance and one --speech-guidance");
    }
    let generator = a.checkpoint.load(true)?;
    let vectors = match &a.vectors {
        Some(path) => Some(text::Vectors::open(path, &text::CachePolicy::Beside)?),
        None => None,
    };
    let takes = demo::sweep::HeldOut::all_in(&a.reference, &generator, vectors.as_ref())?;
    let extractor = match &a.extractor {
        Some(path) => Some(Extractor::load(path).with_context(|| format!("--extractor {}", path.display()))?),
        None => None,
    };
    let sweep = demo::sweep::Sweep {
        generator: &generator,
        takes: &takes,
        extractor: extractor.as_ref(),
        seed: a.seed,
        masked_first_seed: a.masked_first_seed,
    };
    let bar = crate::progress::bar(points.len() as u64, "settings");
    let rows = sweep.rows(&points, &bar)?;
    bar.finish_and_clear();
    demo::sweep::report::write(&rows, Some(&demo::sweep::Point::default_setting()), &a.output)?;
    print!("{}", demo::sweep::report::markdown(&rows));
    eprintln!("wrote {}", a.output.join("sweep.html").display());
    Ok(())
}

fn window_spec(frames: usize, stride: usize) -> anyhow::Result<WindowSpec> {
    if frames < 2 || stride == 0 {
        bail!("--window must be at least 2 frames and --stride at least 1 (got {frames} and {stride})");
    }
    Ok(WindowSpec { frames, stride })
}

fn train_extractor(a: &TrainExtractorArgs) -> anyhow::Result<()> {
    let config = ExtractorConfig {
        kind: match a.kind {
            Kind::Autoencoder => ExtractorKind::Autoencoder,
            Kind::Pca => ExtractorKind::Pca,
        },
        window: window_spec(a.window, a.stride)?,
        latent: a.latent,
        classifier: match a.classifier {
            ClassifierChoice::Softmax => ClassifierKind::Softmax,
            ClassifierChoice::NaiveBayes => ClassifierKind::NaiveBayes,
        },
        training: TrainOptions {
            epochs: a.epochs,
            batch: a.batch,
            lr: a.lr,
            seed: a.seed,
            ..TrainOptions::default()
        },
    };
    let bar = match config.kind {
        ExtractorKind::Autoencoder => ProgressBar::new(a.epochs as u64).with_style(
            ProgressStyle::with_template("autoencoder {bar:30} {pos}/{len} epochs {elapsed} loss {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        ),
        ExtractorKind::Pca => ProgressBar::hidden(),
    };
    let mut on_epoch = |_epoch: usize, loss: f64| {
        bar.set_message(format!("{loss:.4}"));
        bar.inc(1);
    };
    let ex = Extractor::train_from_dir_with(&a.reference, &config, &mut on_epoch)
        .with_context(|| format!("fitting the extractor to {}", a.reference.display()))?;
    bar.finish_and_clear();
    ex.save(&a.output).with_context(|| format!("writing {}", a.output.display()))?;
    let labels = ex.classifier.as_ref().map(|c| c.labels.clone()).unwrap_or_default();
    let kind = match ex.kind() {
        ExtractorKind::Autoencoder => "autoencoder",
        ExtractorKind::Pca => "pca",
    };
    if a.json {
        let explained_variance = match &ex.embedding {
            Embedding::Pca(p) => Some(&p.explained_variance),
            Embedding::Autoencoder(_) => None,
        };
        let out = serde_json::json!({
            "output": a.output, "kind": kind, "latent": ex.latent(), "fps": ex.fps, "window": ex.window,
            "epochs": ex.training_loss.len(), "final_loss": ex.training_loss.last(),
            "explained_variance": explained_variance, "classifier_labels": labels,
            "classifier": ex.classifier.as_ref().map(|c| c.kind().name()),
        });
        println!("{out}");
    } else {
        let loss = ex.training_loss.last().map(|l| format!(", final loss {l:.4}")).unwrap_or_default();
        println!(
            "wrote {} ({kind}, {}-d latent, {} fps{loss}, classifier labels {:?})",
            a.output.display(),
            ex.latent(),
            ex.fps,
            labels
        );
    }
    Ok(())
}

fn read_features(path: &Path) -> anyhow::Result<fileio::Array<f64>> {
    let array =
        fileio::read_npy::<f64>(path).with_context(|| format!("reading features {}", path.display()))?;
    if array.shape.len() != 2 {
        bail!("{}: expected a 2-d array (samples × dims), got shape {:?}", path.display(), array.shape);
    }
    Ok(array)
}

fn frechet(a: &Path, b: &Path, json: bool) -> anyhow::Result<()> {
    let (fa, fb) = (read_features(a)?, read_features(b)?);
    if fa.row_len() != fb.row_len() {
        bail!("{} has {} columns but {} has {}", a.display(), fa.row_len(), b.display(), fb.row_len());
    }
    let f =
        eval::frechet::frechet_distance_of_samples(&fa.data, fa.rows(), &fb.data, fb.rows(), fa.row_len())
            .with_context(|| format!("Fréchet distance of {} and {}", a.display(), b.display()))?;
    if json {
        let out = serde_json::json!({
            "distance": f.distance,
            "mean_term": f.mean_term,
            "cov_term": f.cov_term,
            "eps_fallback": f.eps_fallback,
            "rows_a": fa.rows(),
            "rows_b": fb.rows(),
            "dims": fa.row_len(),
        });
        println!("{out}");
    } else {
        println!("{}", f.distance);
    }
    Ok(())
}

fn report(args: Args) -> anyhow::Result<()> {
    let (Some(reference), Some(generated)) = (args.reference, args.generated) else {
        bail!("eval needs --reference DIR and --generated DIR (or a subcommand; see --help)");
    };
    let config = ReportConfig {
        window: window_spec(args.window, args.stride)?,
        audio_dir: args.audio,
        ..ReportConfig::default()
    };
    let extractor = match &args.extractor {
        Some(p) => Some(Extractor::load(p).with_context(|| format!("loading {}", p.display()))?),
        None => None,
    };
    let report = evaluate_dirs(&reference, &generated, &config, extractor.as_ref())
        .with_context(|| format!("evaluating {} against {}", generated.display(), reference.display()))?;
    let (json_path, html_path) = write_report(&report, &args.output)
        .with_context(|| format!("writing the report to {}", args.output.display()))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{} pairs; wrote {} and {}", report.pairs.len(), json_path.display(), html_path.display());
    }
    Ok(())
}
