//! Writers for the timed formats this crate reads back unchanged: Praat TextGrid (long "ooTextFile"
//! format, as the Montreal Forced Aligner writes it: one IntervalTier "words" covering the whole audio,
//! silences as empty intervals) and `start<TAB>end<TAB>word` lines. Times are written in shortest
//! round-trip form, so a reader gets back exactly the values given.

use crate::Word;
use std::fmt::Write;

/// The TextGrid text of `words` (sorted, non-overlapping) in audio of `duration_s` seconds.
pub fn textgrid(words: &[Word], duration_s: f64) -> String {
    let mut intervals: Vec<(f64, f64, &str)> = Vec::with_capacity(2 * words.len() + 1);
    let mut cursor = 0.0;
    for w in words {
        if w.start_s > cursor {
            intervals.push((cursor, w.start_s, ""));
        }
        intervals.push((w.start_s, w.end_s, &w.label));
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

/// `start<TAB>end<TAB>word` lines (Audacity's label format), one per word; white space inside a word
/// becomes `_` so that each line keeps three fields.
pub fn tsv(words: &[Word]) -> String {
    let mut out = String::with_capacity(32 * words.len());
    for w in words {
        let label: String = w.label.chars().map(|c| if c.is_whitespace() { '_' } else { c }).collect();
        let _ = writeln!(out, "{}\t{}\t{label}", w.start_s, w.end_s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{parse_transcript, Format};

    fn words() -> Vec<Word> {
        [("good", 0.5, 0.8125), ("morning", 0.8125, 1.2000625), ("the", 2.0, 2.1)]
            .map(|(label, start_s, end_s)| Word { start_s, end_s, label: label.into(), line: 0 })
            .to_vec()
    }

    fn spans(words: &[Word]) -> Vec<(f64, f64, &str)> {
        words.iter().map(|w| (w.start_s, w.end_s, w.label.as_str())).collect()
    }

    #[test]
    fn a_textgrid_reads_back_exactly() {
        let text = textgrid(&words(), 3.0);
        let t = parse_transcript(&text, Format::TextGrid, None).unwrap();
        assert_eq!(t.tiers, vec!["words".to_string()]);
        assert_eq!(spans(&t.words), spans(&words()));
        let grid = crate::textgrid::parse(&text).unwrap();
        assert_eq!(grid.xmax_s, 3.0);
        assert_eq!(grid.tiers[0].intervals.len(), 6, "three words, a lead-in, a pause and a tail");
    }

    #[test]
    fn tsv_reads_back_exactly() {
        let t = parse_transcript(&tsv(&words()), Format::Tsv, None).unwrap();
        assert_eq!(spans(&t.words), spans(&words()));
    }
}
