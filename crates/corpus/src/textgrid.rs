//! Praat TextGrid writer (long "ooTextFile" format, as the Montreal Forced Aligner writes it): one
//! IntervalTier "words" covering the whole take, silences as empty intervals. Times are written in
//! shortest round-trip form, so a reader gets back exactly the values given.

use serde::Serialize;
use std::fmt::Write;

/// A word of the transcript with its span, seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Word {
    pub word: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// The TextGrid text of `words` (sorted, non-overlapping) in a take of `duration_s` seconds.
pub fn textgrid(words: &[Word], duration_s: f64) -> String {
    let mut intervals: Vec<(f64, f64, &str)> = Vec::with_capacity(2 * words.len() + 1);
    let mut cursor = 0.0;
    for w in words {
        if w.start_s > cursor {
            intervals.push((cursor, w.start_s, ""));
        }
        intervals.push((w.start_s, w.end_s, &w.word));
        cursor = w.end_s;
    }
    if duration_s > cursor {
        intervals.push((cursor, duration_s, ""));
    }
    let mut out = String::with_capacity(80 * intervals.len() + 300);
    let _ = write!(
        out,
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = {duration_s}\n\
         tiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        \
         name = \"words\"\n        xmin = 0\n        xmax = {duration_s}\n        intervals: size = {}\n",
        intervals.len()
    );
    for (i, (start, end, label)) in intervals.iter().enumerate() {
        let label = label.replace('"', "\"\"");
        let _ = write!(
            out,
            "        intervals [{}]:\n            xmin = {start}\n            xmax = {end}\n            \
             text = \"{label}\"\n",
            i + 1
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_back_with_the_text_crate() {
        let words = vec![
            Word { word: "good".into(), start_s: 0.5, end_s: 0.8125 },
            Word { word: "morning".into(), start_s: 0.8125, end_s: 1.2000625 },
            Word { word: "the".into(), start_s: 2.0, end_s: 2.1 },
        ];
        let text = textgrid(&words, 3.0);
        let t = text::parse_transcript(&text, text::Format::TextGrid, None).unwrap();
        assert_eq!(t.tiers, vec!["words".to_string()]);
        let back: Vec<(f64, f64, &str)> =
            t.words.iter().map(|w| (w.start_s, w.end_s, w.label.as_str())).collect();
        let given: Vec<(f64, f64, &str)> =
            words.iter().map(|w| (w.start_s, w.end_s, w.word.as_str())).collect();
        assert_eq!(back, given);
        let grid = text::textgrid::parse(&text).unwrap();
        assert_eq!(grid.xmax_s, 3.0);
        assert_eq!(grid.tiers[0].intervals.len(), 6, "three words, a lead-in, a pause and a tail");
    }
}
