//! JSON aligners and recognisers: Gentle (`words[]` with `case`, `start`, `end`), OpenAI Whisper
//! (`segments[].words[]` with `word_timestamps=True`), WhisperX (`word_segments[]` or
//! `segments[].words[]`) and the Whisper API's `verbose_json` (top-level `words[]`).
//!
//! Words without times (Gentle's `not-found-in-audio`, WhisperX's unaligned numbers) share the gap
//! between their timed neighbours by character length, as do the words of a segment that has no word
//! list (its text is split on white space).

use crate::words::{check_span, spread};
use crate::{ParseError, Word};
use serde_json::Value;

/// Reads any of the JSON layouts above.
pub fn parse(text: &str) -> Result<Vec<Word>, ParseError> {
    let root: Value =
        serde_json::from_str(text).map_err(|e| ParseError::new(e.line(), format!("invalid JSON: {e}")))?;
    let list = |key: &str| root.get(key).and_then(Value::as_array).filter(|a| !a.is_empty());
    if let Some(words) = list("words").or_else(|| list("word_segments")) {
        return timed_words(words, None, "words");
    }
    let Some(segments) = root.get("segments").and_then(Value::as_array) else {
        return Err(ParseError::new(0, "JSON has no \"words\", \"word_segments\" or \"segments\" list"));
    };
    let mut out = Vec::new();
    for (i, seg) in segments.iter().enumerate() {
        let at = format!("segments[{i}]");
        let span = (time(seg, "start", &at)?, time(seg, "end", &at)?);
        match seg.get("words").and_then(Value::as_array).filter(|a| !a.is_empty()) {
            Some(words) => out.extend(timed_words(words, span.0.zip(span.1), &format!("{at}.words"))?),
            None => {
                let (Some(start), Some(end)) = span else {
                    return Err(ParseError::new(
                        0,
                        format!("{at}: a segment without words needs start and end"),
                    ));
                };
                check_span(start, end, 0).map_err(|e| ParseError::new(0, format!("{at}: {}", e.message)))?;
                let text = seg.get("text").and_then(Value::as_str).unwrap_or("");
                let labels: Vec<String> = text.split_whitespace().map(str::to_string).collect();
                out.extend(spread(start, end, &labels, 0));
            }
        }
    }
    Ok(out)
}

fn time(v: &Value, key: &str, at: &str) -> Result<Option<f64>, ParseError> {
    match v.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(x) => {
            x.as_f64().map(Some).ok_or_else(|| ParseError::new(0, format!("{at}.{key}: not a number: {x}")))
        }
    }
}

/// Word objects (`word` or `text`, optional `start`/`end`) inside an optional segment span.
fn timed_words(items: &[Value], segment: Option<(f64, f64)>, at: &str) -> Result<Vec<Word>, ParseError> {
    let mut entries: Vec<(String, Option<(f64, f64)>)> = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let here = format!("{at}[{i}]");
        let label = item.get("word").or_else(|| item.get("text")).and_then(Value::as_str);
        let label = label.ok_or_else(|| ParseError::new(0, format!("{here}: no \"word\" string")))?.trim();
        let span = match (time(item, "start", &here)?, time(item, "end", &here)?) {
            (Some(s), Some(e)) => {
                check_span(s, e, 0).map_err(|e| ParseError::new(0, format!("{here}: {}", e.message)))?;
                Some((s, e))
            }
            _ => None,
        };
        if !label.is_empty() {
            entries.push((label.to_string(), span));
        }
    }
    fill_gaps(entries, segment, at)
}

/// Runs of untimed words take the gap between the previous word's end (or the segment start) and the
/// next word's start (or the segment end).
fn fill_gaps(
    entries: Vec<(String, Option<(f64, f64)>)>,
    segment: Option<(f64, f64)>,
    at: &str,
) -> Result<Vec<Word>, ParseError> {
    let untimed = entries.iter().filter(|e| e.1.is_none()).count();
    if untimed > 0 {
        tracing::warn!("{at}: {untimed} word(s) without times share the gaps around them");
    }
    let mut out = Vec::with_capacity(entries.len());
    let mut i = 0;
    while i < entries.len() {
        if let Some((s, e)) = entries[i].1 {
            out.push(Word { start_s: s, end_s: e, label: entries[i].0.clone(), line: 0 });
            i += 1;
            continue;
        }
        let run_end = (i..entries.len()).find(|&j| entries[j].1.is_some()).unwrap_or(entries.len());
        let from = out.last().map(|w: &Word| w.end_s).or(segment.map(|s| s.0));
        let to = entries.get(run_end).and_then(|e| e.1).map(|s| s.0).or(segment.map(|s| s.1));
        let (Some(from), Some(to)) = (from.or(to), to.or(from)) else {
            return Err(ParseError::new(0, format!("{at}: no word has times")));
        };
        let labels: Vec<String> = entries[i..run_end].iter().map(|e| e.0.clone()).collect();
        out.extend(spread(from, to.max(from), &labels, 0));
        i = run_end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(words: &[Word]) -> Vec<(String, f64, f64)> {
        words.iter().map(|w| (w.label.clone(), w.start_s, w.end_s)).collect()
    }

    #[test]
    fn gentle_fills_words_not_found_in_audio() {
        let text = r#"{"transcript":"a bb c","words":[
            {"word":"a","case":"success","start":0.0,"end":1.0},
            {"word":"bb","case":"not-found-in-audio"},
            {"word":"c","case":"success","start":2.0,"end":3.0}]}"#;
        let words = parse(text).unwrap();
        assert_eq!(summary(&words)[1], ("bb".into(), 1.0, 2.0));
    }

    #[test]
    fn whisper_segments_with_and_without_words() {
        let text = r#"{"text":"x","segments":[
            {"start":0.0,"end":2.0,"text":" Hello there","words":[
                {"word":" Hello","start":0.0,"end":0.8,"probability":0.9},
                {"word":" there","start":0.9,"end":2.0,"probability":0.8}]},
            {"start":3.0,"end":4.0,"text":" ab cd"}]}"#;
        let got = summary(&parse(text).unwrap());
        assert_eq!(got[0], ("Hello".into(), 0.0, 0.8));
        assert_eq!(got[2], ("ab".into(), 3.0, 3.5));
        assert_eq!(got[3], ("cd".into(), 3.5, 4.0));
    }

    #[test]
    fn whisperx_word_segments_and_errors() {
        let text = r#"{"segments":[],"word_segments":[{"word":"one","start":1,"end":1.5,"score":0.9},
            {"word":"2"},{"word":"three","start":2.0,"end":2.5}]}"#;
        assert_eq!(summary(&parse(text).unwrap())[1], ("2".into(), 1.5, 2.0));
        assert_eq!(parse("{\n\"words\": [\n}").unwrap_err().line, 3);
        let err = parse(r#"{"words":[{"word":"a","start":2,"end":1}]}"#).unwrap_err();
        assert!(err.message.contains("words[0]") && err.message.contains("before start"), "{err:?}");
        assert!(parse(r#"{"words":[{"word":"a"}]}"#).unwrap_err().message.contains("no word has times"));
    }
}
