//! A deterministic, licence-free synthetic corpus of speech and gesture whose relation is known, in the
//! ZeroEGGS layout (so `ohgesture prepare` reads it like the real data).
//!
//! * Speech ([`speech`], [`prosody`], [`lexicon`]): words from a fixed lexicon in phrases, syllables
//!   with a pitch contour, formants and consonant noise, stressed syllables louder, higher, longer and
//!   after a short closure (sharp onsets); pauses between phrases; 16 kHz mono 16-bit WAV.
//! * Transcript ([`textgrid`]): a Praat TextGrid with a `words` tier; word vectors ([`vectors`]).
//! * Motion ([`gesture`], [`skeleton`]): 60 fps BVH on the 75-joint ZeroEGGS skeleton with our own
//!   bone lengths; beat gestures whose speed minima land on the stressed syllables, emotion-dependent
//!   posture, stroke size and tempo, idle sway and breathing.
//! * Emotions ([`style`]): the six of the papers, each with a prosody and a gesture style.
//!
//! [`write`] makes the folder; [`take::generate`] makes one take in memory (e.g. held-out speech).
//!
//! ```no_run
//! let config = corpus::CorpusConfig { takes_per_emotion: 2, take_seconds: 8.0, ..Default::default() };
//! let summary = corpus::write(&config, std::path::Path::new("corpus"), &indicatif::ProgressBar::hidden())?;
//! println!("{} takes in {}", summary.takes, summary.out_dir.display());
//! # Ok::<(), corpus::Error>(())
//! ```

pub mod gesture;
pub mod layout;
pub mod lexicon;
pub mod prosody;
pub mod rng;
pub mod skeleton;
pub mod speech;
pub mod style;
pub mod take;
pub mod textgrid;
pub mod vectors;

pub use style::{Emotion, Style};
pub use take::{generate, Take};
pub use textgrid::Word;

use layout::{CorpusTake, Existing, CORPUS_JSON, GENERATOR, INFO_CSV, TAKE_EXTENSIONS, VECTORS_VEC};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Random stream of the voice draws (the takes' own streams are below 2⁴⁰).
const VOICE_STREAM: u64 = 1 << 50;

/// What to generate. Every output is a function of these values (and the crate version).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorpusConfig {
    /// Seed of everything (default 0).
    pub seed: u64,
    /// Takes of each of the six emotions (default 8); with two or more, the last is marked validation.
    pub takes_per_emotion: usize,
    /// Length of every take, seconds (default 20, at least 5).
    pub take_seconds: f64,
    /// Speak each take in the prosody of an emotion drawn from the seed, independent of its gesture
    /// emotion (default false: the voice matches). With independent voices the emotion label is the
    /// only cue to the gesture style, so a model trained on them must follow the label it is given.
    pub independent_voices: bool,
    /// Dimension of the word vectors (default [`vectors::DEFAULT_DIM`] = 16).
    pub vector_dim: usize,
}

impl Default for CorpusConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            takes_per_emotion: 8,
            take_seconds: 20.0,
            vector_dim: vectors::DEFAULT_DIM,
            independent_voices: false,
        }
    }
}

impl CorpusConfig {
    /// Longest take accepted, seconds.
    pub const MAX_TAKE_SECONDS: f64 = 3600.0;

    fn check(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::Config(m));
        if self.takes_per_emotion == 0 || self.takes_per_emotion > 999 / Emotion::TAKE_ORDER.len() {
            return bad(format!("takes per emotion must be 1..=166, not {}", self.takes_per_emotion));
        }
        if !(self.take_seconds >= 5.0 && self.take_seconds <= Self::MAX_TAKE_SECONDS) {
            return bad(format!("take length must be 5..=3600 s, not {}", self.take_seconds));
        }
        if !(1..=1024).contains(&self.vector_dim) {
            return bad(format!("vector dimension must be 1..=1024, not {}", self.vector_dim));
        }
        Ok(())
    }

    /// The emotion whose prosody take `name` is spoken in.
    fn voice(&self, take: &CorpusTake) -> Emotion {
        if !self.independent_voices {
            return take.emotion;
        }
        let mut rng = rng::Rng::new(self.seed, VOICE_STREAM + take.number as u64);
        Emotion::TAKE_ORDER[rng.index(Emotion::TAKE_ORDER.len())]
    }

    /// Every take, in file order.
    pub fn takes(&self) -> Vec<CorpusTake> {
        let n = self.takes_per_emotion;
        let styles = Emotion::TAKE_ORDER.into_iter().flat_map(|e| (0..n).map(move |k| (e, k)));
        styles
            .enumerate()
            .map(|(i, (emotion, k))| CorpusTake {
                number: i + 1,
                emotion,
                index: k,
                validation: n >= 2 && k == n - 1,
            })
            .collect()
    }
}

/// Why a corpus could not be written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("invalid corpus configuration: {0}")]
    Config(String),
    #[error(
        "{path}: the folder is not empty and holds no corpus ({CORPUS_JSON} missing or not ours; it has {}); \
         choose an empty or new folder",
        entries.join(", ")
    )]
    NotACorpus { path: PathBuf, entries: Vec<String> },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    File(#[from] fileio::Error),
    #[error("take {name}: {source}")]
    Motion { name: String, source: motion::BvhError },
    #[error("take {name}: writing the WAV: {source}")]
    Wav { name: String, source: hound::Error },
}

/// What [`write`] made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub out_dir: PathBuf,
    pub takes: usize,
    pub validation_takes: usize,
    pub total_seconds: f64,
    pub words: usize,
    pub stresses: usize,
    /// Vocabulary size of `vectors.vec`.
    pub vocabulary: usize,
}

/// One take's entry in `corpus.json`: the ground truth.
#[derive(Serialize)]
struct TakeRecord {
    name: String,
    emotion: &'static str,
    /// The emotion whose prosody the speech has.
    voice: &'static str,
    validation: bool,
    duration_s: f64,
    words: Vec<Word>,
    /// Onsets of the stressed syllables: the beats gestures land on.
    stresses_s: Vec<f64>,
    phrases_s: Vec<(f64, f64)>,
}

/// An emotion's parameters in `corpus.json`.
#[derive(Serialize)]
struct StyleRecord {
    emotion: &'static str,
    prosody: style::Prosody,
    gesture: style::GestureStyle,
}

#[derive(Serialize)]
struct Manifest<'a> {
    generator: &'static str,
    version: &'static str,
    config: &'a CorpusConfig,
    sample_rate_hz: u32,
    fps: f64,
    vectors: &'static str,
    /// The known relation: each emotion's prosody and gesture parameters.
    styles: Vec<StyleRecord>,
    takes: &'a [TakeRecord],
}

/// Writes the corpus of `config` into `out_dir` (created if missing): per take `<stem>.bvh`, `.wav`
/// and `.TextGrid` (takes in parallel), then `vectors.vec`, `info.csv` and `corpus.json`, each atomically. A folder that
/// already holds a corpus is regenerated (takes it listed that the new one lacks are removed); the same
/// config gives byte-identical files. A non-empty folder that is not a corpus is refused.
pub fn write(
    config: &CorpusConfig,
    out_dir: &Path,
    progress: &indicatif::ProgressBar,
) -> Result<Summary, Error> {
    config.check()?;
    let io = |source| Error::Io { path: out_dir.to_path_buf(), source };
    let stale = match layout::inspect(out_dir).map_err(io)? {
        Existing::Empty => Vec::new(),
        Existing::Corpus { stems } => stems,
        Existing::Other { entries } => return Err(Error::NotACorpus { path: out_dir.into(), entries }),
    };
    std::fs::create_dir_all(out_dir).map_err(io)?;
    let names = config.takes();
    progress.set_length(names.len() as u64);
    let takes = names
        .par_iter()
        .map(|name| {
            let record = write_take(out_dir, name, config);
            progress.inc(1);
            record
        })
        .collect::<Result<Vec<_>, _>>()?;
    let stems: Vec<String> = names.iter().map(|t| t.name().stem).collect();
    remove_stale(out_dir, &stale, &stems)?;
    fileio::write_atomic(
        &out_dir.join(VECTORS_VEC),
        vectors::vec_text(config.seed, config.vector_dim).as_bytes(),
    )?;
    let rows: Vec<(CorpusTake, f64)> =
        names.iter().cloned().zip(takes.iter().map(|t| t.duration_s)).collect();
    fileio::write_atomic(&out_dir.join(INFO_CSV), layout::info_csv(&rows).as_bytes())?;
    let manifest = manifest(config, &takes);
    let json = serde_json::to_string_pretty(&manifest).expect("the manifest is plain data");
    fileio::write_atomic(&out_dir.join(CORPUS_JSON), json.as_bytes())?;
    Ok(Summary {
        out_dir: out_dir.to_path_buf(),
        takes: takes.len(),
        validation_takes: names.iter().filter(|n| n.validation).count(),
        total_seconds: takes.iter().map(|t| t.duration_s).sum(),
        words: takes.iter().map(|t| t.words.len()).sum(),
        stresses: takes.iter().map(|t| t.stresses_s.len()).sum(),
        vocabulary: lexicon::all_words().count(),
    })
}

/// Generates one take, writes its three files and returns its ground truth.
fn write_take(out_dir: &Path, name: &CorpusTake, config: &CorpusConfig) -> Result<TakeRecord, Error> {
    let (stem, emotion) = (name.name().stem, name.emotion);
    let voice = config.voice(name);
    let take = take::generate_voiced(emotion, voice, config.seed, name.index as u64, config.take_seconds)
        .map_err(|source| Error::Motion { name: stem.clone(), source })?;
    take.write_files(out_dir, &stem)?;
    Ok(TakeRecord {
        name: stem,
        emotion: emotion.name(),
        voice: voice.name(),
        validation: name.validation,
        duration_s: take.duration_s,
        words: take.words,
        stresses_s: take.stresses_s,
        phrases_s: take.phrases_s,
    })
}

/// Removes the files of takes an earlier corpus in the folder had and this one lacks.
fn remove_stale(out_dir: &Path, old: &[String], new: &[String]) -> Result<(), Error> {
    let valid = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_');
    for stem in old.iter().filter(|s| valid(s) && !new.contains(s)) {
        for ext in TAKE_EXTENSIONS {
            let path = out_dir.join(format!("{stem}.{ext}"));
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(Error::Io { path, source: e });
                }
                _ => {}
            }
        }
    }
    Ok(())
}

fn manifest<'a>(config: &'a CorpusConfig, takes: &'a [TakeRecord]) -> Manifest<'a> {
    Manifest {
        generator: GENERATOR,
        version: env!("CARGO_PKG_VERSION"),
        config,
        sample_rate_hz: prosody::SAMPLE_RATE_HZ,
        fps: gesture::FPS,
        vectors: VECTORS_VEC,
        styles: Emotion::TAKE_ORDER
            .iter()
            .map(|e| StyleRecord { emotion: e.name(), prosody: e.prosody(), gesture: e.gesture() })
            .collect(),
        takes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn small(takes_per_emotion: usize) -> CorpusConfig {
        CorpusConfig { seed: 9, takes_per_emotion, take_seconds: 5.0, vector_dim: 4, ..Default::default() }
    }

    fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
            .collect()
    }

    #[test]
    fn writes_the_zeroeggs_layout_and_regenerates_identically() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("corpus");
        let summary = write(&small(2), &out, &indicatif::ProgressBar::hidden()).unwrap();
        assert_eq!((summary.takes, summary.validation_takes), (12, 6));
        assert!(summary.stresses > 12 && summary.words > summary.stresses);
        let first = files(&out);
        assert_eq!(first.len(), 12 * 3 + 3, "{:?}", first.keys().collect::<Vec<_>>());
        for stem in ["001_Neutral_0_x_1_0", "004_Sad_1_x_1_0", "012_Angry_1_x_1_0"] {
            for ext in TAKE_EXTENSIONS {
                assert!(first.contains_key(&format!("{stem}.{ext}")), "{stem}.{ext}");
            }
        }
        let info = String::from_utf8(first[INFO_CSV].clone()).unwrap();
        assert_eq!(info.lines().count(), 13);
        assert_eq!(info.lines().filter(|l| l.ends_with(",TRUE")).count(), 6);
        assert!(info.contains("\n004_Sad_1.wav,") && info.contains(",Sad,1,"));
        let json: serde_json::Value = serde_json::from_slice(&first[CORPUS_JSON]).unwrap();
        assert_eq!(json["config"]["seed"], 9);
        assert_eq!(json["takes"].as_array().unwrap().len(), 12);
        assert_eq!(json["takes"][3]["emotion"], "Sad");
        assert!(!json["takes"][3]["stresses_s"].as_array().unwrap().is_empty());
        assert!(String::from_utf8_lossy(&first[VECTORS_VEC]).starts_with("44 4\n"));
        assert_eq!(json["styles"][2]["emotion"], "Happy");
        assert!(json["styles"][2]["prosody"]["f0_hz"].as_f64().unwrap() > 200.0);
        assert_eq!(json["styles"][2]["emotion"], "Happy");
        assert!(json["styles"][2]["prosody"]["f0_hz"].as_f64().unwrap() > 200.0);

        write(&small(2), &out, &indicatif::ProgressBar::hidden()).unwrap();
        assert!(files(&out) == first, "regenerating changed the files");
    }

    #[test]
    fn fewer_takes_remove_the_old_ones_and_foreign_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        write(&small(2), dir.path(), &indicatif::ProgressBar::hidden()).unwrap();
        write(&small(1), dir.path(), &indicatif::ProgressBar::hidden()).unwrap();
        let names = files(dir.path());
        assert_eq!(names.len(), 6 * 3 + 3);
        assert!(names.contains_key("006_Angry_0_x_1_0.bvh") && !names.contains_key("012_Angry_1_x_1_0.bvh"));

        let other = tempfile::tempdir().unwrap();
        std::fs::write(other.path().join("thesis.tex"), "mine").unwrap();
        let err = write(&small(1), other.path(), &indicatif::ProgressBar::hidden()).unwrap_err();
        assert!(matches!(err, Error::NotACorpus { .. }), "{err}");
        assert!(err.to_string().contains("thesis.tex"), "{err}");
        assert_eq!(files(other.path()).len(), 1, "nothing written");
    }

    #[test]
    fn bad_configurations_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        for config in [
            CorpusConfig { takes_per_emotion: 0, ..small(1) },
            CorpusConfig { take_seconds: 1.0, ..small(1) },
            CorpusConfig { take_seconds: f64::NAN, ..small(1) },
            CorpusConfig { vector_dim: 0, ..small(1) },
        ] {
            let err = write(&config, dir.path(), &indicatif::ProgressBar::hidden()).unwrap_err();
            assert!(matches!(err, Error::Config(_)), "{err}");
        }
        assert!(files(dir.path()).is_empty());
    }
}
