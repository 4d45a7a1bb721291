//! Timed words and the checks every reader's output goes through.

use serde::Serialize;

/// One word with its time span in seconds from the start of the audio. `line` is the 1-based line of
/// the transcript it came from (0 where the format has no lines, e.g. generated words).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Word {
    pub start_s: f64,
    pub end_s: f64,
    pub label: String,
    #[serde(skip)]
    pub line: usize,
}

/// A parsed transcript: the words in time order (silences, i.e. empty labels, already dropped).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Transcript {
    pub format: crate::Format,
    /// The TextGrid tier(s) the words came from; empty for other formats.
    pub tiers: Vec<String>,
    /// False for a plain transcript without times (`.lab`, `.txt`): every word then has start = end = 0
    /// until [`Transcript::spread_over`] gives it a share of the audio.
    pub timed: bool,
    pub words: Vec<Word>,
    /// Words that were not in time order in the file and were moved by the sort.
    pub reordered: usize,
    /// Neighbouring words (after sorting) whose spans overlap by more than 1 µs.
    pub overlapping: usize,
}

impl Transcript {
    /// Sorts `words` by (start, end), stably, and counts what was out of order or overlapping; both are
    /// reported with a `tracing` warning, never dropped.
    pub fn new(format: crate::Format, tiers: Vec<String>, timed: bool, mut words: Vec<Word>) -> Self {
        let reordered = count_out_of_order(&words);
        if reordered > 0 {
            words.sort_by(|a, b| a.start_s.total_cmp(&b.start_s).then(a.end_s.total_cmp(&b.end_s)));
            tracing::warn!("{reordered} word(s) were out of time order and have been sorted");
        }
        let overlapping = words.windows(2).filter(|w| w[1].start_s < w[0].end_s - 1e-6).count();
        if overlapping > 0 && timed {
            tracing::warn!("{overlapping} word(s) overlap the previous word; later words win in alignment");
        }
        Self { format, tiers, timed, words, reordered, overlapping }
    }

    /// Gives the words of an untimed transcript consecutive spans covering `0 .. duration_s`, in
    /// proportion to their length in characters (see [`spread`]). Timed transcripts are left alone.
    pub fn spread_over(&mut self, duration_s: f64) {
        if self.timed {
            return;
        }
        let labels: Vec<String> = self.words.iter().map(|w| w.label.clone()).collect();
        self.words = spread(0.0, duration_s, &labels, 0);
        self.timed = true;
    }
}

/// Words whose start is earlier than the largest start before them (each counted once).
fn count_out_of_order(words: &[Word]) -> usize {
    let mut latest = f64::NEG_INFINITY;
    let mut count = 0;
    for w in words {
        if w.start_s < latest {
            count += 1;
        } else {
            latest = w.start_s;
        }
    }
    count
}

/// Shares the span `start_s .. end_s` among `labels` in proportion to their length in Unicode
/// characters (each counts at least 1), in order, without gaps. This is how segment-level timings
/// (SRT, WebVTT, Whisper segments without word times, multi-word TextGrid intervals, a contraction
/// expanded into two words) become word timings: longer words take longer to say, which tracks speech
/// better than an even split.
pub fn spread(start_s: f64, end_s: f64, labels: &[String], line: usize) -> Vec<Word> {
    let weights: Vec<f64> = labels.iter().map(|l| l.chars().count().max(1) as f64).collect();
    let total: f64 = weights.iter().sum();
    let span = end_s - start_s;
    let mut acc = 0.0;
    let mut out = Vec::with_capacity(labels.len());
    for (label, w) in labels.iter().zip(&weights) {
        let s = start_s + span * acc / total;
        acc += w;
        let e = if out.len() + 1 == labels.len() { end_s } else { start_s + span * acc / total };
        out.push(Word { start_s: s, end_s: e, label: label.clone(), line });
    }
    out
}

/// Splits a label on white space; a label that is one word comes back as one word with its own span.
pub(crate) fn split_interval(start_s: f64, end_s: f64, label: &str, line: usize) -> Vec<Word> {
    let parts: Vec<String> = label.split_whitespace().map(str::to_string).collect();
    match parts.len() {
        0 => Vec::new(),
        1 => vec![Word { start_s, end_s, label: parts.into_iter().next().unwrap_or_default(), line }],
        _ => spread(start_s, end_s, &parts, line),
    }
}

/// Checks a span read from line `line`: finite, not negative, end not before start.
pub(crate) fn check_span(start_s: f64, end_s: f64, line: usize) -> Result<(), crate::ParseError> {
    if !start_s.is_finite() || !end_s.is_finite() {
        return Err(crate::ParseError::new(
            line,
            format!("time is not a finite number ({start_s}, {end_s})"),
        ));
    }
    if start_s < 0.0 {
        return Err(crate::ParseError::new(line, format!("negative start time {start_s} s")));
    }
    if end_s < start_s {
        return Err(crate::ParseError::new(line, format!("end {end_s} s is before start {start_s} s")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(s: f64, e: f64, l: &str) -> Word {
        Word { start_s: s, end_s: e, label: l.into(), line: 1 }
    }

    #[test]
    fn spread_is_proportional_to_characters_and_covers_the_span() {
        let words = spread(1.0, 2.0, &["a".into(), "bbb".into()], 3);
        assert_eq!(words.len(), 2);
        assert!((words[0].end_s - 1.25).abs() < 1e-12);
        assert_eq!(words[1].start_s, words[0].end_s);
        assert_eq!(words[1].end_s, 2.0);
        assert_eq!(words[1].line, 3);
    }

    #[test]
    fn unsorted_words_are_sorted_and_counted() {
        let t = Transcript::new(
            crate::Format::Tsv,
            vec![],
            true,
            vec![w(2.0, 3.0, "c"), w(0.0, 1.0, "a"), w(0.5, 1.5, "b")],
        );
        let labels: Vec<&str> = t.words.iter().map(|w| w.label.as_str()).collect();
        assert_eq!(labels, ["a", "b", "c"]);
        assert_eq!(t.reordered, 2);
        assert_eq!(t.overlapping, 1);
    }

    #[test]
    fn bad_spans_are_rejected_with_their_line() {
        assert_eq!(check_span(2.0, 1.0, 7).unwrap_err().line, 7);
        assert!(check_span(-0.1, 1.0, 1).is_err());
        assert!(check_span(f64::NAN, 1.0, 1).is_err());
        assert!(check_span(1.0, 1.0, 1).is_ok());
    }

    #[test]
    fn untimed_words_spread_over_the_audio() {
        let mut t =
            Transcript::new(crate::Format::Plain, vec![], false, vec![w(0.0, 0.0, "ab"), w(0.0, 0.0, "cd")]);
        t.spread_over(4.0);
        assert!(t.timed);
        assert_eq!((t.words[1].start_s, t.words[1].end_s), (2.0, 4.0));
    }
}
