//! The ZeroEGGS layout: take names, their speech and transcripts, styles and splits.
//!
//! A take is `NNN_Style_k[_mirror]_x_r.bvh` (e.g. `015_Happy_4_mirror_x_1_0.bvh`: take 4 of style Happy,
//! mirrored, speed ratio 1.0) with its speech `<stem>.wav` beside it (PEERS.md §C.1). The style is
//! `stem.split('_')[1]`, as the peers parse it (§C.6). A mirrored take without its own WAV or
//! transcript uses those of the un-mirrored take (same speech, same timing).
//!
//! Transcripts have the take's stem, optionally with a further infix: `<stem>.TextGrid`,
//! `<stem>.words.tsv`, … in any format the `text` crate reads; with several, the first of
//! [`TRANSCRIPT_EXTENSIONS`] wins.
//!
//! The split comes from `info.csv`'s validation flag for the take's base name (`015_Happy_4_mirror`);
//! a take without a row is in the validation split when it sits in a folder named `valid`
//! (ZeroEGGS `trimmed/valid/`), else in the training split.

use crate::error::{io_at, Error, Result};
use crate::info::ValidationFlags;
use crate::styles::StyleMap;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
pub use takes::TakeName;

/// Transcript extensions searched, in order of preference (lower case).
pub const TRANSCRIPT_EXTENSIONS: [&str; 7] = ["textgrid", "csv", "tsv", "json", "srt", "vtt", "lab"];

/// Training or validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Valid,
}

impl Split {
    pub const ALL: [Split; 2] = [Split::Train, Split::Valid];

    /// `train` or `valid`: the shard file prefix and the manifest's name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Valid => "valid",
        }
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

/// A usable take: its files, emotion and split.
#[derive(Debug, Clone, PartialEq)]
pub struct Take {
    pub name: TakeName,
    pub bvh: PathBuf,
    pub wav: PathBuf,
    pub transcript: Option<PathBuf>,
    /// Index into [`model::EMOTIONS`].
    pub emotion: usize,
    pub split: Split,
}

/// A take that was found and not used, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub take: String,
    pub reason: String,
}

/// The takes of a folder.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Corpus {
    /// BVH files found.
    pub found: usize,
    /// Usable takes, sorted by name.
    pub takes: Vec<Take>,
    pub skipped: Vec<Skipped>,
}

/// Scans `dir` (recursively, skipping hidden folders and `exclude`) for takes.
pub fn scan(dir: &Path, styles: &StyleMap, flags: &ValidationFlags, exclude: &Path) -> Result<Corpus> {
    if !dir.is_dir() {
        return Err(Error::NoFolder { path: dir.into() });
    }
    let exclude = std::fs::canonicalize(exclude).ok();
    let mut bvhs = BTreeMap::new();
    let mut corpus = Corpus::default();
    for path in files_under(dir, exclude.as_deref())? {
        if !has_extension(&path, "bvh") {
            continue;
        }
        corpus.found += 1;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if let Some(first) = bvhs.insert(stem.clone(), path.clone()) {
            bvhs.insert(stem.clone(), first.clone());
            corpus.skipped.push(Skipped {
                take: stem,
                reason: format!("duplicate name: {} is used, {} is not", first.display(), path.display()),
            });
        }
    }
    for (stem, bvh) in bvhs {
        match classify(&stem, bvh, styles, flags) {
            Ok(take) => corpus.takes.push(take),
            Err(reason) => corpus.skipped.push(Skipped { take: stem, reason }),
        }
    }
    Ok(corpus)
}

/// The take of one BVH file, or why it is skipped.
fn classify(
    stem: &str,
    bvh: PathBuf,
    styles: &StyleMap,
    flags: &ValidationFlags,
) -> std::result::Result<Take, String> {
    let name = TakeName::parse(stem).ok_or("the name is not NNN_Style_k[_mirror]_x_r (no style field)")?;
    let emotion = styles.emotion_of(&name.style).ok_or_else(|| {
        format!(
            "style '{}' is not one of the six emotions (map it to one in the styles: {}=Emotion)",
            name.style, name.style
        )
    })?;
    let folder = bvh.parent().unwrap_or(Path::new("."));
    let stems: Vec<String> = std::iter::once(name.stem.clone()).chain(name.unmirrored_stem()).collect();
    let wav = stems
        .iter()
        .map(|s| folder.join(format!("{s}.wav")))
        .find(|p| p.is_file())
        .ok_or_else(|| format!("no speech {stem}.wav beside the BVH"))?;
    let transcript = stems.iter().find_map(|s| find_transcript(folder, s));
    let in_valid_folder = folder.file_name().is_some_and(|f| f.eq_ignore_ascii_case("valid"));
    let split = match flags.is_validation(&name.base).unwrap_or(in_valid_folder) {
        true => Split::Valid,
        false => Split::Train,
    };
    Ok(Take { name, bvh, wav, transcript, emotion, split })
}

/// `<stem>.<ext>` or `<stem>.<anything>.<ext>` in `folder`, by [`TRANSCRIPT_EXTENSIONS`] preference.
fn find_transcript(folder: &Path, stem: &str) -> Option<PathBuf> {
    let prefix = format!("{stem}.");
    let mut candidates: Vec<(usize, PathBuf)> = std::fs::read_dir(folder)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&prefix)))
        .filter_map(|p| {
            let ext = p.extension()?.to_string_lossy().to_lowercase();
            Some((TRANSCRIPT_EXTENSIONS.iter().position(|e| *e == ext)?, p))
        })
        .collect();
    candidates.sort();
    candidates.into_iter().next().map(|(_, p)| p)
}

fn has_extension(path: &Path, ext: &str) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// Every file under `dir`, depth first, sorted; hidden entries and `exclude` are left out.
fn files_under(dir: &Path, exclude: Option<&Path>) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> =
        std::fs::read_dir(dir).map_err(io_at(dir))?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for path in entries {
        let hidden = path.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if hidden {
            continue;
        }
        if path.is_dir() {
            let canonical = std::fs::canonicalize(&path).ok();
            if exclude.is_none() || canonical.as_deref() != exclude {
                out.extend(files_under(&path, exclude)?);
            }
        } else {
            out.push(path);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanning_finds_speech_transcripts_styles_and_splits() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("valid")).unwrap();
        let touch = |rel: &str| std::fs::write(d.join(rel), b"x").unwrap();
        for f in [
            "011_Happy_0_x_1_0.bvh",
            "011_Happy_0_x_1_0.wav",
            "011_Happy_0_x_1_0.words.tsv",
            "011_Happy_0_x_1_0.TextGrid",
            "011_Happy_0_mirror_x_1_0.bvh",
            "015_Happy_4_x_1_0.bvh",
            "015_Happy_4_x_1_0.wav",
            "067_Speech_2_x_1_0.bvh",
            "067_Speech_2_x_1_0.wav",
            "006_Sad_0_x_1_0.bvh",
            "valid/007_Sad_1_x_1_0.bvh",
            "valid/007_Sad_1_x_1_0.wav",
            "notes.txt",
        ] {
            touch(f);
        }
        let flags =
            ValidationFlags::parse("anim_bvh,validation\n015_Happy_4.bvh,TRUE\n", Path::new("info.csv"))
                .unwrap();
        let corpus = scan(d, &StyleMap::default(), &flags, &d.join("out")).unwrap();
        assert_eq!(corpus.found, 6);
        let names: Vec<(&str, usize, Split)> =
            corpus.takes.iter().map(|t| (t.name.stem.as_str(), t.emotion, t.split)).collect();
        assert_eq!(
            names,
            [
                ("007_Sad_1_x_1_0", 1, Split::Valid),
                ("011_Happy_0_mirror_x_1_0", 0, Split::Train),
                ("011_Happy_0_x_1_0", 0, Split::Train),
                ("015_Happy_4_x_1_0", 0, Split::Valid),
            ]
        );
        let mirror = &corpus.takes[1];
        assert_eq!(mirror.wav, d.join("011_Happy_0_x_1_0.wav"));
        assert_eq!(mirror.transcript.as_deref(), Some(d.join("011_Happy_0_x_1_0.TextGrid").as_path()));
        assert_eq!(corpus.takes[3].transcript, None);
        let skipped: Vec<&str> = corpus.skipped.iter().map(|s| s.take.as_str()).collect();
        assert_eq!(skipped, ["006_Sad_0_x_1_0", "067_Speech_2_x_1_0"]);
        assert!(corpus.skipped[0].reason.contains("no speech 006_Sad_0_x_1_0.wav"));
        assert!(corpus.skipped[1].reason.contains("style 'Speech' is not one of the six emotions"));

        let mapped = scan(d, &StyleMap::parse("Speech=Neutral").unwrap(), &flags, d).unwrap();
        assert!(mapped.takes.iter().any(|t| t.name.style == "Speech" && t.emotion == 2));
        assert!(matches!(
            scan(&d.join("nope"), &StyleMap::default(), &flags, d),
            Err(Error::NoFolder { .. })
        ));
    }
}
