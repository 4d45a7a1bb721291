//! The ZeroEGGS folder layout: take names, `info.csv`, and recognising an existing corpus folder.
//!
//! ZeroEGGS numbers its takes across styles (`001_Neutral_0` … `005_Neutral_4`, `006_Sad_0` …); the
//! trimmed files the DiffuseStyleGesture pipeline reads are `<name>_x_1_0.{bvh,wav}` (time-stretch
//! ratio 1.0), and `info.csv` has one row per take with its style and a `validation` flag (ZeroEGGS
//! holds out the last take of each style). The corpus follows all of this.

use std::fmt::Write;
use std::path::Path;
use takes::{Emotion, TakeName};

/// The file that marks a folder as a corpus (and describes it).
pub const CORPUS_JSON: &str = "corpus.json";
/// The ZeroEGGS take table.
pub const INFO_CSV: &str = "info.csv";
/// The word vectors.
pub const VECTORS_VEC: &str = "vectors.vec";
/// `generator` value in `corpus.json`.
pub const GENERATOR: &str = "ohgesture corpus";
/// File extensions of one take.
pub const TAKE_EXTENSIONS: [&str; 3] = ["bvh", "wav", "TextGrid"];

/// A take's identity in the layout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CorpusTake {
    /// 1-based number across all styles.
    pub number: usize,
    pub emotion: Emotion,
    /// 0-based index within the style.
    pub index: usize,
    pub validation: bool,
}

impl CorpusTake {
    /// Its ZeroEGGS name: base `003_Happy_2`, stem `003_Happy_2_x_1_0`.
    pub fn name(&self) -> TakeName {
        TakeName::numbered(self.number, self.emotion.name(), self.index)
    }
}

/// An `HH:MM:SS:FF` timecode at 30 frames per second (ZeroEGGS' audio timecodes).
fn timecode(seconds: f64) -> String {
    let frames = (seconds * 30.0).round() as u64;
    let (s, f) = (frames / 30, frames % 30);
    format!("{:02}:{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60, f)
}

/// `info.csv` with the ZeroEGGS columns, one row per take of `(name, duration_s)`. Timecodes start at
/// zero (the files are already trimmed); there is no clap and one capture session.
pub fn info_csv(takes: &[(CorpusTake, f64)]) -> String {
    let mut out = String::from(
        "audio_filename,audio_start_time,audio_end_time,audio_duration,audio_clap_time,anim_fbx_file,\
         anim_start_time,anim_end_time,anim_duration,anim_clap_time,style,capture_session,\
         acting_start_time,acting_end_time,anim_bvh,validation\n",
    );
    for (take, duration_s) in takes {
        let (base, zero, end) = (take.name().base, timecode(0.0), timecode(*duration_s));
        let flag = if take.validation { "TRUE" } else { "FALSE" };
        let _ = writeln!(
            out,
            "{base}.wav,{zero},{end},{end},,,{zero},{end},{end},No Clapping,{},1,{zero},{end},{base}.bvh,{flag}",
            take.emotion
        );
    }
    out
}

/// What an output folder holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Existing {
    /// Missing or empty.
    Empty,
    /// A corpus: the file stems listed in its `corpus.json`.
    Corpus { stems: Vec<String> },
    /// Something else; a few of its entries, for the error message.
    Other { entries: Vec<String> },
}

/// Looks at `dir` before writing a corpus into it.
pub fn inspect(dir: &Path) -> std::io::Result<Existing> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Empty),
        Err(e) => return Err(e),
    };
    let mut names: Vec<String> =
        entries.map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned())).collect::<Result<_, _>>()?;
    if names.is_empty() {
        return Ok(Existing::Empty);
    }
    names.sort();
    let json = std::fs::read(dir.join(CORPUS_JSON)).ok();
    let parsed = json.and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
    match parsed.filter(|v| v["generator"] == GENERATOR) {
        Some(v) => {
            let stems = v["takes"].as_array().into_iter().flatten();
            let stems = stems.filter_map(|t| t["name"].as_str().map(str::to_string)).collect();
            Ok(Existing::Corpus { stems })
        }
        None => Ok(Existing::Other { entries: names.into_iter().take(5).collect() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_info_rows_follow_zeroeggs() {
        let name = CorpusTake { number: 13, emotion: Emotion::Happy, index: 2, validation: false };
        assert_eq!(name.name().stem, "013_Happy_2_x_1_0");
        assert_eq!(timecode(3725.5), "01:02:05:15");
        let held = CorpusTake { number: 14, emotion: Emotion::Happy, index: 3, validation: true };
        let csv = info_csv(&[(name, 20.0), (held, 19.5)]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 16);
        let row: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(row.len(), 16);
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        assert_eq!(row[col("audio_filename")], "014_Happy_3.wav");
        assert_eq!(row[col("anim_bvh")], "014_Happy_3.bvh");
        assert_eq!(row[col("style")], "Happy");
        assert_eq!(row[col("validation")], "TRUE");
        assert_eq!(row[col("audio_duration")], "00:00:19:15");
    }

    #[test]
    fn folders_are_recognised() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(inspect(&dir.path().join("missing")).unwrap(), Existing::Empty);
        assert_eq!(inspect(dir.path()).unwrap(), Existing::Empty);
        std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
        assert_eq!(inspect(dir.path()).unwrap(), Existing::Other { entries: vec!["notes.txt".into()] });
        let json = format!(r#"{{"generator": "{GENERATOR}", "takes": [{{"name": "001_Neutral_0_x_1_0"}}]}}"#);
        std::fs::write(dir.path().join(CORPUS_JSON), json).unwrap();
        assert_eq!(
            inspect(dir.path()).unwrap(),
            Existing::Corpus { stems: vec!["001_Neutral_0_x_1_0".into()] }
        );
    }
}
