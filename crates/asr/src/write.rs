//! A transcription as a file: openai-whisper's JSON (`text`, `segments[].words[]`, `language`),
//! a Praat TextGrid with a `words` tier, or `start<TAB>end<TAB>word` lines; all three read back by
//! `text::read_transcript` unchanged.

use crate::Transcription;
use serde_json::{json, Value};
use std::path::Path;

/// The output formats, by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    Json,
    TextGrid,
    Tsv,
}

impl OutputFormat {
    /// By extension (`.json`, `.TextGrid`, `.tsv`), else `None`.
    pub fn from_path(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_lowercase().as_str() {
            "json" => Some(Self::Json),
            "textgrid" => Some(Self::TextGrid),
            "tsv" | "txt" => Some(Self::Tsv),
            _ => None,
        }
    }
}

/// openai-whisper's result layout.
pub fn json(t: &Transcription) -> Value {
    let segments: Vec<Value> = t
        .segments
        .iter()
        .enumerate()
        .map(|(id, s)| {
            let words: Vec<Value> = s
                .words
                .iter()
                .map(|w| json!({"word": w.word, "start": w.start_s, "end": w.end_s, "probability": w.probability}))
                .collect();
            json!({
                "id": id, "start": s.start_s, "end": s.end_s, "text": s.decoded.text, "tokens": s.decoded.tokens,
                "temperature": s.decoded.temperature, "avg_logprob": s.decoded.avg_logprob,
                "compression_ratio": s.decoded.compression_ratio, "no_speech_prob": s.decoded.no_speech_prob,
                "words": words,
            })
        })
        .collect();
    json!({"text": t.text(), "segments": segments, "language": t.language})
}

/// The file's text in `format`.
pub fn render(t: &Transcription, format: OutputFormat) -> String {
    match format {
        OutputFormat::Json => serde_json::to_string_pretty(&json(t)).expect("JSON values serialise") + "\n",
        OutputFormat::TextGrid => text::write::textgrid(&t.words(), t.duration_s),
        OutputFormat::Tsv => text::write::tsv(&t.words()),
    }
}
