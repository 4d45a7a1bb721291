//! SRT and WebVTT subtitles. Each cue's words share the cue's time by character length (see
//! [`crate::spread`]); markup (`<i>`, `<v Speaker>`, `<c.class>`, inline `<00:00:01.000>` stamps,
//! `{\an8}`) is removed and the common entities decoded.

use crate::decode::lines;
use crate::words::{check_span, spread};
use crate::{ParseError, Word};

/// Reads SRT or WebVTT (the same cue structure: an optional id line, `start --> end [settings]`, text
/// lines, a blank line). WebVTT's header, NOTE, STYLE and REGION blocks are skipped.
pub fn parse(text: &str) -> Result<Vec<Word>, ParseError> {
    let mut words = Vec::new();
    let mut block: Vec<(usize, &str)> = Vec::new();
    for (n, line) in lines(text).chain(std::iter::once((0, ""))) {
        if !line.trim().is_empty() {
            block.push((n, line));
            continue;
        }
        if !block.is_empty() {
            words.extend(cue(&block)?);
            block.clear();
        }
    }
    Ok(words)
}

fn cue(block: &[(usize, &str)]) -> Result<Vec<Word>, ParseError> {
    let first = block[0].1.trim_start_matches('\u{feff}').trim();
    if ["WEBVTT", "NOTE", "STYLE", "REGION"].iter().any(|k| first.starts_with(k)) {
        return Ok(Vec::new());
    }
    let Some(t) = block.iter().take(2).position(|(_, l)| l.contains("-->")) else {
        return Err(ParseError::new(
            block[0].0,
            format!("expected a cue timing `start --> end`, found \"{first}\""),
        ));
    };
    let (n, timing) = block[t];
    let (start, rest) = timing.split_once("-->").expect("checked above");
    let end = rest.split_whitespace().next().unwrap_or("");
    let (start, end) = (timestamp(start.trim(), n)?, timestamp(end, n)?);
    check_span(start, end, n)?;
    let text: Vec<String> = block[t + 1..].iter().map(|(_, l)| strip_markup(l)).collect();
    let labels: Vec<String> = text.iter().flat_map(|l| l.split_whitespace()).map(str::to_string).collect();
    Ok(spread(start, end, &labels, n))
}

/// `HH:MM:SS,mmm`, `HH:MM:SS.mmm` or `MM:SS.mmm` in seconds.
fn timestamp(s: &str, line: usize) -> Result<f64, ParseError> {
    let bad = || ParseError::new(line, format!("'{s}' is not a timestamp like 00:01:02,500 or 01:02.500"));
    let parts: Vec<&str> = s.split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(bad());
    }
    let secs: f64 = parts[parts.len() - 1].replace(',', ".").parse().map_err(|_| bad())?;
    let mut total = secs;
    for (k, p) in parts[..parts.len() - 1].iter().rev().enumerate() {
        let v: u64 = p.trim().parse().map_err(|_| bad())?;
        total += v as f64 * 60f64.powi(k as i32 + 1);
    }
    Ok(total)
}

fn strip_markup(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut depth = (0, 0);
    for c in line.chars() {
        match c {
            '<' => depth.0 += 1,
            '>' if depth.0 > 0 => depth.0 -= 1,
            '{' => depth.1 += 1,
            '}' if depth.1 > 0 => depth.1 -= 1,
            c if depth == (0, 0) => out.push(c),
            _ => {}
        }
    }
    out.replace("&nbsp;", " ").replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srt_cues_spread_by_characters() {
        let srt = "1\r\n00:00:01,000 --> 00:00:02,000\r\n<i>ab</i> abcd\r\n\r\n2\r\n00:00:03,000 --> 00:00:04,500\r\nc\r\n";
        let words = parse(srt).unwrap();
        let got: Vec<(&str, f64, f64)> =
            words.iter().map(|w| (w.label.as_str(), w.start_s, w.end_s)).collect();
        assert_eq!(got[0].0, "ab");
        assert!((got[0].2 - (1.0 + 1.0 / 3.0)).abs() < 1e-12);
        assert_eq!(got[1], ("abcd", got[0].2, 2.0));
        assert_eq!(got[2], ("c", 3.0, 4.5));
        assert_eq!(words[2].line, 6);
    }

    #[test]
    fn webvtt_header_notes_settings_and_tags() {
        let vtt = "WEBVTT - x\n\nNOTE a comment\nmore\n\nid-1\n01:02.000 --> 01:03.000 align:start\n\
                   <v Bob>Hi &amp; <00:01:02.500><c>bye</c>\n";
        let words = parse(vtt).unwrap();
        let labels: Vec<&str> = words.iter().map(|w| w.label.as_str()).collect();
        assert_eq!(labels, ["Hi", "&", "bye"]);
        assert_eq!((words[0].start_s, words[2].end_s), (62.0, 63.0));
    }

    #[test]
    fn malformed_cues_name_the_line() {
        assert_eq!(parse("1\n00:00:01,000 --> 00:0x:02,000\nhi\n").unwrap_err().line, 2);
        assert_eq!(parse("1\n00:00:01,000 --> 00:00:02,000\nhi\n\njust text\n").unwrap_err().line, 5);
        assert!(parse("1\n00:00:03,000 --> 00:00:02,000\nhi\n")
            .unwrap_err()
            .message
            .contains("before start"));
    }
}
