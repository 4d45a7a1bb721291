//! Transcript formats, their detection, and the one entry point [`read_transcript`].

mod json;
mod subtitles;
mod table;
pub mod textgrid;
pub mod write;

use crate::decode::{decode, lines};
use crate::error::io_error;
use crate::{ParseError, Result, Transcript, Word};
use serde::Serialize;
use std::path::Path;

/// The transcript formats read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Praat TextGrid, long or short text format (MFA's default output).
    TextGrid,
    /// CSV: MFA `Begin,End,Label,Type,Speaker`, or `word,aligned,start,end`, or `start,end,word`.
    Csv,
    /// `start end word` lines, tab- or space-separated (`.tsv`, Audacity labels).
    Tsv,
    /// Gentle, Whisper, WhisperX or Whisper-API JSON.
    Json,
    Srt,
    Vtt,
    /// A transcript without times (MFA's `.lab` input, a `.txt`).
    Plain,
}

impl Format {
    pub const NAMES: &'static str = "textgrid, csv, tsv, json, srt, vtt, plain";

    /// By file extension; `None` for an extension that does not decide (`.txt`, none, unknown).
    pub fn from_extension(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_lowercase();
        Some(match ext.as_str() {
            "textgrid" => Format::TextGrid,
            "csv" => Format::Csv,
            "tsv" => Format::Tsv,
            "json" => Format::Json,
            "srt" => Format::Srt,
            "vtt" => Format::Vtt,
            "lab" => Format::Plain,
            _ => return None,
        })
    }

    /// By content: the first lines of the decoded text.
    pub fn sniff(text: &str) -> Self {
        let head: Vec<&str> = lines(text).map(|(_, l)| l.trim()).filter(|l| !l.is_empty()).take(3).collect();
        let first = head.first().copied().unwrap_or("").trim_start_matches('\u{feff}');
        let two_numbers = |l: &str, sep: &dyn Fn(&str) -> Vec<String>| {
            let f = sep(l);
            f.len() >= 2 && f[0].trim().parse::<f64>().is_ok() && f[1].trim().parse::<f64>().is_ok()
        };
        let commas = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
        let blanks = |l: &str| l.split_whitespace().map(str::to_string).collect::<Vec<_>>();
        if first.starts_with("File type") || first.contains("ooTextFile") {
            Format::TextGrid
        } else if first.starts_with("WEBVTT") {
            Format::Vtt
        } else if first.starts_with('{') {
            Format::Json
        } else if head.iter().any(|l| l.contains("-->")) {
            Format::Srt
        } else if first.to_lowercase().starts_with("begin,end")
            || head.iter().any(|l| {
                let f = commas(l);
                f.len() >= 3
                    && (two_numbers(l, &commas)
                        || f.iter().filter(|x| x.trim().parse::<f64>().is_ok()).count() >= 2)
            })
        {
            Format::Csv
        } else if head.iter().any(|l| two_numbers(l, &blanks)) {
            Format::Tsv
        } else {
            Format::Plain
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Ok(match s.to_lowercase().as_str() {
            "textgrid" => Format::TextGrid,
            "csv" | "mfa" => Format::Csv,
            "tsv" | "list" => Format::Tsv,
            "json" | "gentle" | "whisper" | "whisperx" => Format::Json,
            "srt" => Format::Srt,
            "vtt" | "webvtt" => Format::Vtt,
            "plain" | "lab" | "txt" => Format::Plain,
            _ => return Err(format!("unknown transcript format '{s}' (one of {})", Format::NAMES)),
        })
    }
}

/// How to read a transcript: a forced format (else extension, then content) and a TextGrid tier
/// (else `words`/`word`).
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    pub format: Option<Format>,
    pub tier: Option<String>,
}

/// Reads a transcript file of any supported format into time-sorted words.
pub fn read_transcript(path: &Path, options: &ReadOptions) -> Result<Transcript> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let text = decode(&bytes).map_err(|e| e.at(path))?;
    let format =
        options.format.or_else(|| Format::from_extension(path)).unwrap_or_else(|| Format::sniff(&text));
    tracing::debug!("{}: reading as {format:?}", path.display());
    parse_transcript(&text, format, options.tier.as_deref()).map_err(|e| e.at(path))
}

/// Parses decoded text in a known format.
pub fn parse_transcript(
    text: &str,
    format: Format,
    tier: Option<&str>,
) -> std::result::Result<Transcript, ParseError> {
    let (words, tiers) = match format {
        Format::TextGrid => textgrid::words(&textgrid::parse(text)?, tier)?,
        Format::Csv => (table::parse_csv(text)?, Vec::new()),
        Format::Tsv => (table::parse_list(text)?, Vec::new()),
        Format::Json => (json::parse(text)?, Vec::new()),
        Format::Srt | Format::Vtt => (subtitles::parse(text)?, Vec::new()),
        Format::Plain => (plain(text), Vec::new()),
    };
    Ok(Transcript::new(format, tiers, format != Format::Plain, words))
}

/// The words of a plain transcript, untimed (start = end = 0).
fn plain(text: &str) -> Vec<Word> {
    lines(text)
        .flat_map(|(n, l)| {
            l.split_whitespace().map(move |w| Word {
                start_s: 0.0,
                end_s: 0.0,
                label: w.to_string(),
                line: n,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_sniffing() {
        assert_eq!(Format::sniff("File type = \"ooTextFile\"\n"), Format::TextGrid);
        assert_eq!(Format::sniff("\u{feff}WEBVTT\n\n"), Format::Vtt);
        assert_eq!(Format::sniff("{\"words\": []}"), Format::Json);
        assert_eq!(Format::sniff("1\n00:00:01,000 --> 00:00:02,000\nhi\n"), Format::Srt);
        assert_eq!(Format::sniff("Begin,End,Label,Type,Speaker\n"), Format::Csv);
        assert_eq!(Format::sniff("I,i,5.94,6.08\n"), Format::Csv);
        assert_eq!(Format::sniff("0.13 0.43 Nice\n"), Format::Tsv);
        assert_eq!(Format::sniff("5.98\t6.06\ti\r\n"), Format::Tsv);
        assert_eq!(Format::sniff("Nice to meet you all, this is a test.\n"), Format::Plain);
    }

    #[test]
    fn extension_decides_and_names_parse() {
        assert_eq!(Format::from_extension(Path::new("a.TextGrid")), Some(Format::TextGrid));
        assert_eq!(Format::from_extension(Path::new("a.txt")), None);
        assert_eq!("WhisperX".parse::<Format>(), Ok(Format::Json));
        assert!("doc".parse::<Format>().is_err());
    }

    #[test]
    fn plain_text_is_untimed() {
        let t = parse_transcript("hello there\nfriend\n", Format::Plain, None).unwrap();
        assert!(!t.timed);
        assert_eq!(t.words.len(), 3);
        assert_eq!(t.words[2].line, 2);
    }
}
