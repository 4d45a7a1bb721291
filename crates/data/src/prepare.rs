//! `prepare`: a ZeroEGGS-layout folder → a dataset folder (DESIGN.md §1, §4).
//!
//! 1. [`crate::layout::scan`] finds the takes, their emotions and splits (others are reported, skipped).
//! 2. Each take's features are computed in parallel ([`crate::take::compute`]) into the cache, unless
//!    the cache already holds them for the same inputs and options ([`crate::cache`]): a second run
//!    with nothing changed rebuilds nothing, a changed input rebuilds that take only.
//! 3. From the cache: f64 statistics of motion and speech features over the training split
//!    (`stats.safetensors`), then the shards with both normalised, then `manifest.json`, each written atomically. The manifest is removed
//!    first and written last, so an interrupted run never leaves a manifest that disagrees with the
//!    shards. When the manifest's `build_key` shows the shards already hold this exact content, they
//!    are not rewritten.

use crate::cache::{CacheEntry, Stream, TakeCache};
use crate::error::{Error, Result};
use crate::info::ValidationFlags;
use crate::inputs::{sha256_parts, FileStamp};
use crate::layout::{scan, Corpus, Skipped, Split, Take};
use crate::manifest::{window_count, AudioInfo, Clip, ClipInputs, Manifest, SplitInfo, MANIFEST_FILE};
use crate::shards::{shard_path, training_stats, write_split};
use crate::styles::StyleMap;
use crate::take::{compute, AudioEncoder, FeatureOptions};
use crate::transcripts::{self, Transcriber};
use crate::Dataset;
use motion::features::layout::DIMS;
use motion::stats::STATS_FILE;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to build.
#[derive(Clone)]
pub struct PrepareOptions {
    /// The ZeroEGGS-layout folder (searched recursively).
    pub zeggs: PathBuf,
    /// The dataset folder (created).
    pub output: PathBuf,
    pub features: FeatureOptions,
    pub styles: StyleMap,
    /// The validation flags; `None`: `<zeggs>/info.csv` when it exists.
    pub info: Option<PathBuf>,
    /// Frames per window (88), window step (10) and seed frames at the start of a window (8).
    pub window: usize,
    pub stride: usize,
    pub seed_frames: usize,
    /// Worker threads (`None`: one per core).
    pub jobs: Option<usize>,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// Makes the transcripts of takes that have none (with word vectors only; see
    /// [`crate::transcripts`]).
    pub transcriber: Option<std::sync::Arc<dyn Transcriber>>,
}

impl PrepareOptions {
    /// The peers' settings: 20 fps, acoustic audio features, no text, 88-frame windows every 10 frames
    /// with 8 seed frames.
    pub fn new(zeggs: impl Into<PathBuf>, output: impl Into<PathBuf>) -> Self {
        Self {
            zeggs: zeggs.into(),
            output: output.into(),
            features: FeatureOptions {
                fps: 20.0,
                audio: AudioEncoder::Acoustic,
                vectors: None,
                loudness: false,
            },
            styles: StyleMap::default(),
            info: None,
            window: 88,
            stride: 10,
            seed_frames: 8,
            jobs: None,
            progress: false,
            transcriber: None,
        }
    }
}

/// What a run did (printed by `ohgesture prepare --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub dataset: PathBuf,
    pub takes_found: usize,
    pub takes_used: usize,
    pub skipped: Vec<Skipped>,
    /// Used takes without a transcript (their text is zeros); 0 without word vectors.
    pub without_transcript: usize,
    /// Takes transcribed by this run (`transcriber`); those transcribed before are reused.
    pub transcribed: usize,
    pub audio: AudioInfo,
    pub text_dim: Option<usize>,
    pub train: SplitInfo,
    pub valid: SplitInfo,
    /// Takes whose features were computed, and takes taken from the cache.
    pub rebuilt: usize,
    pub unchanged: usize,
    /// Frames of the rebuilt takes, and their rate over the feature phase.
    pub rebuilt_frames: usize,
    pub rebuilt_frames_per_second: f64,
    /// False when the shards already held this content.
    pub shards_written: bool,
    pub seconds: f64,
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}: {} takes found, {} used, {} skipped; {} rebuilt, {} unchanged; {:.1} s",
            self.dataset.display(),
            self.takes_found,
            self.takes_used,
            self.skipped.len(),
            self.rebuilt,
            self.unchanged,
            self.seconds
        )?;
        for s in [("train", &self.train), ("valid", &self.valid)] {
            writeln!(f, "  {}: {} clips, {} frames, {} windows", s.0, s.1.clips, s.1.frames, s.1.windows)?;
        }
        if self.transcribed > 0 {
            writeln!(f, "  {} takes transcribed into {}", self.transcribed, transcripts::TRANSCRIPTS_DIR)?;
        }
        for s in &self.skipped {
            writeln!(f, "  skipped {}: {}", s.take, s.reason)?;
        }
        Ok(())
    }
}

/// A take after the feature phase.
struct Prepared {
    take: Take,
    entry: CacheEntry,
    rebuilt: bool,
}

/// Builds (or brings up to date) the dataset `options.output` from `options.zeggs`.
pub fn prepare(options: &PrepareOptions) -> Result<Report> {
    let started = Instant::now();
    check_options(options)?;
    let flags = validation_flags(options)?;
    let mut corpus = scan(&options.zeggs, &options.styles, &flags, &options.output)?;
    if corpus.takes.is_empty() {
        return Err(no_takes(&options.zeggs, &corpus));
    }
    std::fs::create_dir_all(&options.output).map_err(crate::error::io_at(&options.output))?;
    let transcribed = match (&options.transcriber, &options.features.vectors) {
        (Some(t), Some(_)) => transcripts::fill(&mut corpus.takes, &options.output, t.as_ref())?,
        _ => 0,
    };
    let cache = TakeCache::new(&options.output)?;
    remove_leftovers(&[
        options.output.as_path(),
        cache.dir(),
        &options.output.join(transcripts::TRANSCRIPTS_DIR),
    ]);
    let features_started = Instant::now();
    let prepared = run_takes(&corpus.takes, &cache, options)?;
    let feature_seconds = features_started.elapsed().as_secs_f64();
    let mut skipped = corpus.skipped.clone();
    let manifest = assemble(&prepared, options, &mut skipped);
    if manifest.clips.is_empty() {
        return Err(no_takes(&options.zeggs, &Corpus { skipped, ..corpus }));
    }
    if manifest.train.clips == 0 {
        return Err(Error::NoTrainTakes { dir: options.zeggs.clone() });
    }
    let shards_written = !up_to_date(&options.output, &manifest);
    if shards_written {
        write_dataset(&options.output, &cache, &prepared, &manifest)?;
    }
    let rebuilt: Vec<&Prepared> = prepared.iter().filter(|p| p.rebuilt).collect();
    let rebuilt_frames = rebuilt.iter().map(|p| p.entry.frames).sum();
    let with_text = options.features.vectors.is_some();
    Ok(Report {
        dataset: options.output.clone(),
        takes_found: corpus.found,
        takes_used: manifest.clips.len(),
        skipped,
        without_transcript: if with_text {
            manifest.clips.iter().filter(|c| !c.transcript).count()
        } else {
            0
        },
        transcribed,
        audio: manifest.audio.clone(),
        text_dim: manifest.text_dim,
        train: manifest.train.clone(),
        valid: manifest.valid.clone(),
        rebuilt: rebuilt.len(),
        unchanged: prepared.len() - rebuilt.len(),
        rebuilt_frames,
        rebuilt_frames_per_second: rebuilt_frames as f64 / feature_seconds.max(1e-9),
        shards_written,
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn check_options(o: &PrepareOptions) -> Result<()> {
    if o.window == 0 || o.stride == 0 || o.seed_frames >= o.window {
        return Err(Error::Options(format!(
            "window {} and stride {} must be positive and seed frames {} fewer than the window",
            o.window, o.stride, o.seed_frames
        )));
    }
    let fps = o.features.fps;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::Setting { name: "fps", message: format!("{fps}: expected a positive number") });
    }
    if matches!(o.features.audio, AudioEncoder::Wavlm { .. }) && fps != 20.0 {
        return Err(Error::Options(format!(
            "WavLM features follow the peers' 20 fps windows, not {fps} fps"
        )));
    }
    if o.jobs == Some(0) {
        return Err(Error::Setting { name: "jobs", message: "0: expected at least 1".into() });
    }
    Ok(())
}

/// Removes the temporary files of an atomic write that a killed run (SIGKILL, power loss) left behind.
fn remove_leftovers(dirs: &[&Path]) {
    let leftovers = dirs.iter().filter_map(|d| std::fs::read_dir(d).ok()).flatten().filter_map(|e| e.ok());
    for entry in leftovers {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(".ohgesture-") && name.ends_with(".tmp") {
            tracing::info!("removing {}, left by an interrupted run", entry.path().display());
            if let Err(e) = std::fs::remove_file(entry.path()) {
                tracing::warn!("{}: {e}", entry.path().display());
            }
        }
    }
}

fn validation_flags(options: &PrepareOptions) -> Result<ValidationFlags> {
    let default = options.zeggs.join("info.csv");
    match &options.info {
        Some(path) => ValidationFlags::read(path),
        None if default.is_file() => ValidationFlags::read(&default),
        None => {
            tracing::warn!("{}: no info.csv; every take goes to the training split", options.zeggs.display());
            Ok(ValidationFlags::default())
        }
    }
}

fn no_takes(dir: &Path, corpus: &Corpus) -> Error {
    let detail: Vec<String> =
        corpus.skipped.iter().take(5).map(|s| format!("{}: {}", s.take, s.reason)).collect();
    let more = corpus.skipped.len().saturating_sub(5);
    let detail = match (detail.is_empty(), more) {
        (true, _) => String::new(),
        (false, 0) => format!("; skipped {}", detail.join("; ")),
        (false, n) => format!("; skipped {} and {n} more", detail.join("; ")),
    };
    Error::NoTakes { dir: dir.into(), found: corpus.found, detail }
}

/// The feature phase over every take, in parallel with a progress bar; fails with every failed take.
fn run_takes(takes: &[Take], cache: &TakeCache, options: &PrepareOptions) -> Result<Vec<Prepared>> {
    let bar = if options.progress {
        indicatif::ProgressBar::new(takes.len() as u64).with_style(
            indicatif::ProgressStyle::with_template("prepare {bar:30} {pos}/{len} takes {elapsed} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        )
    } else {
        indicatif::ProgressBar::hidden()
    };
    let work = || {
        takes
            .par_iter()
            .map(|take| {
                let result = prepare_take(take, cache, &options.features);
                bar.inc(1);
                result
            })
            .collect::<Vec<_>>()
    };
    let results = match options.jobs {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::Setting { name: "jobs", message: format!("{n}: {e}") })?
            .install(work),
        None => work(),
    };
    bar.finish_and_clear();
    let (ok, failed): (Vec<_>, Vec<_>) = results.into_iter().partition(Result::is_ok);
    let mut failed: Vec<Error> = failed.into_iter().filter_map(Result::err).collect();
    match failed.len() {
        0 => Ok(ok.into_iter().filter_map(Result::ok).collect()),
        1 => Err(failed.remove(0)),
        count => {
            let first = Box::new(failed.remove(0));
            let others: Vec<String> = failed.iter().take(3).map(|e| e.to_string()).collect();
            Err(Error::Takes { count, first, others: format!("; then: {}", others.join("; ")) })
        }
    }
}

/// One take: from the cache when its inputs and options are unchanged, else computed and cached.
fn prepare_take(take: &Take, cache: &TakeCache, options: &FeatureOptions) -> Result<Prepared> {
    let name = &take.name.stem;
    let previous = cache.entry(name);
    let prev = previous.as_ref();
    let bvh = FileStamp::of(&take.bvh, prev.map(|p| &p.bvh))?;
    let wav = FileStamp::of(&take.wav, prev.map(|p| &p.wav))?;
    // The transcript only matters with word vectors.
    let transcript = match (&take.transcript, &options.vectors) {
        (Some(t), Some(_)) => Some(FileStamp::of(t, prev.and_then(|p| p.transcript.as_ref()))?),
        _ => None,
    };
    let fingerprint = options.fingerprint();
    let key = CacheEntry::key_of(&bvh, &wav, transcript.as_ref(), &fingerprint);
    if let Some(p) = prev.filter(|p| p.key == key && cache.is_complete(name, p)) {
        let entry = CacheEntry { bvh, wav, transcript, ..p.clone() };
        if &entry != p {
            cache.write_entry(name, &entry)?;
        }
        return Ok(Prepared { take: take.clone(), entry, rebuilt: false });
    }
    tracing::info!("{name}: computing features");
    let f = compute(take, options)?;
    let entry = CacheEntry {
        key,
        bvh,
        wav,
        transcript,
        options: fingerprint,
        frames: f.frames,
        audio_dim: options.audio.dim(),
        text_dim: options.text_dim(),
        words: f.words,
        oov_words: f.oov_words,
    };
    cache.write(name, &entry, &f)?;
    Ok(Prepared { take: take.clone(), entry, rebuilt: true })
}

/// The manifest of the prepared takes: training clips first, each split in name order. Takes shorter
/// than one window are moved to `skipped`.
fn assemble(prepared: &[Prepared], options: &PrepareOptions, skipped: &mut Vec<Skipped>) -> Manifest {
    let mut clips = Vec::new();
    let mut totals = [SplitInfo::default(), SplitInfo::default()];
    for split in Split::ALL {
        for p in prepared.iter().filter(|p| p.take.split == split) {
            let windows = window_count(p.entry.frames, options.window, options.stride);
            if windows == 0 {
                skipped.push(Skipped {
                    take: p.take.name.stem.clone(),
                    reason: format!(
                        "{} frames, shorter than one {}-frame window",
                        p.entry.frames, options.window
                    ),
                });
                continue;
            }
            let total = &mut totals[split.index()];
            clips.push(Clip {
                name: p.take.name.stem.clone(),
                style: p.take.name.style.clone(),
                emotion: p.take.emotion,
                split,
                frames: p.entry.frames,
                offset: total.frames,
                first_window: total.windows,
                windows,
                transcript: p.entry.transcript.is_some(),
                key: p.entry.key.clone(),
                inputs: ClipInputs {
                    bvh: p.entry.bvh.clone(),
                    wav: p.entry.wav.clone(),
                    transcript: p.entry.transcript.clone(),
                },
            });
            total.clips += 1;
            total.frames += p.entry.frames;
            total.windows += windows;
        }
    }
    let [train, valid] = totals;
    let mut manifest = Manifest {
        format: crate::manifest::FORMAT.into(),
        version: crate::manifest::FORMAT_VERSION,
        fps: options.features.fps,
        window: options.window,
        stride: options.stride,
        seed_frames: options.seed_frames,
        features: DIMS,
        audio: AudioInfo { encoder: options.features.audio.name().into(), dim: options.features.audio.dim() },
        text_dim: options.features.text_dim(),
        emotions: model::EMOTIONS.iter().map(|s| s.to_string()).collect(),
        train,
        valid,
        clips,
        build_key: String::new(),
    };
    manifest.build_key = build_key(&manifest);
    manifest
}

/// SHA-256 over what the shards and statistics depend on (not the file stamps).
fn build_key(m: &Manifest) -> String {
    let mut parts = vec![format!(
        "v{} fps {} window {} stride {} seed {} audio {} {} text {:?}",
        m.version, m.fps, m.window, m.stride, m.seed_frames, m.audio.encoder, m.audio.dim, m.text_dim
    )];
    parts.extend(
        m.clips.iter().map(|c| format!("{} {} {:?} {} {}", c.name, c.key, c.split, c.emotion, c.frames)),
    );
    sha256_parts(&parts)
}

/// Whether `dir` holds a valid dataset with this build key.
fn up_to_date(dir: &Path, manifest: &Manifest) -> bool {
    Dataset::open(dir)
        .is_ok_and(|d| d.info().build_key == manifest.build_key && dir.join(STATS_FILE).is_file())
}

/// Statistics, shards and manifest (the manifest removed first, written last).
fn write_dataset(dir: &Path, cache: &TakeCache, prepared: &[Prepared], manifest: &Manifest) -> Result<()> {
    let manifest_path = dir.join(MANIFEST_FILE);
    match std::fs::remove_file(&manifest_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(crate::error::io_at(&manifest_path)(e))
        }
        _ => {}
    }
    let entry_of = |name: &str| prepared.iter().find(|p| p.take.name.stem == name).map(|p| &p.entry);
    let of_split = |split: Split| -> Vec<(&Clip, &CacheEntry)> {
        manifest
            .clips
            .iter()
            .filter(|c| c.split == split)
            .filter_map(|c| Some((c, entry_of(&c.name)?)))
            .collect()
    };
    let stats = training_stats(cache, &of_split(Split::Train), manifest.audio.dim)?;
    stats.write_safetensors(&dir.join(STATS_FILE))?;
    let text = manifest.text_dim.is_some();
    for split in Split::ALL {
        write_split(dir, split, cache, &of_split(split), &stats, text)?;
        if !text {
            let stale = shard_path(dir, split, Stream::Text);
            if stale.exists() {
                std::fs::remove_file(&stale).map_err(crate::error::io_at(&stale))?;
            }
        }
    }
    manifest.write(&manifest_path)
}
