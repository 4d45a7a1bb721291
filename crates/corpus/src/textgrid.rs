//! A take's words as a Praat TextGrid (the `text` crate's writer: one IntervalTier "words" covering the
//! whole take, silences as empty intervals, times that read back exactly).

use serde::Serialize;

/// A word of the transcript with its span, seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Word {
    pub word: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// The TextGrid text of `words` (sorted, non-overlapping) in a take of `duration_s` seconds.
pub fn textgrid(words: &[Word], duration_s: f64) -> String {
    let words: Vec<text::Word> = words
        .iter()
        .map(|w| text::Word { start_s: w.start_s, end_s: w.end_s, label: w.word.clone(), line: 0 })
        .collect();
    text::write::textgrid(&words, duration_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_words_read_back_with_the_text_crate() {
        let words = vec![
            Word { word: "good".into(), start_s: 0.5, end_s: 0.8125 },
            Word { word: "morning".into(), start_s: 2.0, end_s: 2.1 },
        ];
        let t = text::parse_transcript(&textgrid(&words, 3.0), text::Format::TextGrid, None).unwrap();
        let back: Vec<(f64, f64, &str)> =
            t.words.iter().map(|w| (w.start_s, w.end_s, w.label.as_str())).collect();
        assert_eq!(back, vec![(0.5, 0.8125, "good"), (2.0, 2.1, "morning")]);
    }
}
