//! Line-based word lists: `start end word` (tab- or space-separated: the OHGesture `.tsv`, Audacity
//! labels, DiffuseStyleGesture's `_process.tsv`) and CSV (Montreal Forced Aligner's
//! `Begin,End,Label,Type,Speaker`, and the headerless `Word,aligned,start,end` of other aligners).

use crate::decode::lines;
use crate::words::{check_span, split_interval};
use crate::{ParseError, Word};

/// `start end word` lines; the word is the rest of the line (several words share the span by
/// character length). A first line that does not start with two numbers is a header; `#` starts a
/// comment line; a line with only two times is silence.
pub fn parse_list(text: &str) -> Result<Vec<Word>, ParseError> {
    let mut words = Vec::new();
    for (n, raw) in lines(text) {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> =
            if line.contains('\t') { line.split('\t').collect() } else { line.split_whitespace().collect() };
        let times =
            (fields.first().map(|f| f.trim().parse::<f64>()), fields.get(1).map(|f| f.trim().parse::<f64>()));
        match times {
            (Some(Ok(start)), Some(Ok(end))) => {
                check_span(start, end, n)?;
                words.extend(split_interval(start, end, &fields[2..].join(" "), n));
            }
            _ if words.is_empty() && n == 1 => {} // header
            _ => return Err(ParseError::new(n, format!("expected `start end word`, found \"{line}\""))),
        }
    }
    Ok(words)
}

/// Which columns hold what.
#[derive(Debug, PartialEq)]
struct Columns {
    start: usize,
    end: usize,
    label: usize,
    kind: Option<usize>,
}

/// CSV with a header naming its columns (`Begin`/`start`, `End`/`end`, `Label`/`word`/`text`, and
/// `Type`: only rows of type `words` are kept, as OHGesture's `word2vec.py` did), or without a header:
/// 5 columns `begin,end,label,type,speaker`, 4 columns `word,aligned,start,end` (the first column, the
/// transcript's own word, is used: the aligned one is `<unk>` where the aligner did not know it), or 3
/// columns `start,end,word`.
pub fn parse_csv(text: &str) -> Result<Vec<Word>, ParseError> {
    let mut cols: Option<Columns> = None;
    let mut words = Vec::new();
    for (n, raw) in lines(text) {
        if raw.trim().is_empty() {
            continue;
        }
        let fields = split_csv(raw, n)?;
        let c = match &cols {
            Some(c) => c,
            None => {
                let (c, is_header) = columns(&fields, n)?;
                cols = Some(c);
                if is_header {
                    continue;
                }
                cols.as_ref().expect("just set")
            }
        };
        let get = |i: usize| {
            fields.get(i).map(String::as_str).ok_or_else(|| {
                ParseError::new(n, format!("expected at least {} columns, found {}", i + 1, fields.len()))
            })
        };
        if let Some(k) = c.kind {
            if !get(k)?.trim().eq_ignore_ascii_case("words") {
                continue;
            }
        }
        let num = |i: usize| {
            let f = get(i)?;
            f.trim()
                .parse::<f64>()
                .map_err(|_| ParseError::new(n, format!("column {}: '{f}' is not a time", i + 1)))
        };
        let (start, end) = (num(c.start)?, num(c.end)?);
        check_span(start, end, n)?;
        words.extend(split_interval(start, end, get(c.label)?, n));
    }
    Ok(words)
}

fn columns(fields: &[String], line: usize) -> Result<(Columns, bool), ParseError> {
    let lower: Vec<String> = fields.iter().map(|f| f.trim().to_lowercase()).collect();
    let find = |names: &[&str]| lower.iter().position(|f| names.contains(&f.as_str()));
    let header = (
        find(&["begin", "start", "start_time", "tmin"]),
        find(&["end", "stop", "end_time", "tmax"]),
        find(&["label", "word", "text", "token"]),
    );
    if let (Some(start), Some(end), Some(label)) = header {
        return Ok((Columns { start, end, label, kind: find(&["type", "tier"]) }, true));
    }
    let is_num: Vec<bool> = fields.iter().map(|f| f.trim().parse::<f64>().is_ok()).collect();
    let c = match (fields.len(), is_num.as_slice()) {
        (5, [true, true, ..]) => Columns { start: 0, end: 1, label: 2, kind: Some(3) },
        (4, [_, _, true, true]) => Columns { start: 2, end: 3, label: 0, kind: None },
        (3, [true, true, _]) => Columns { start: 0, end: 1, label: 2, kind: None },
        _ => {
            return Err(ParseError::new(
                line,
                "unknown CSV layout: expected a header with Begin,End,Label[,Type] or rows \
                 begin,end,label,type,speaker / word,aligned,start,end / start,end,word",
            ))
        }
    };
    Ok((c, false))
}

/// Splits one CSV line: commas, `"quoted, fields"` with `""` for a quote.
fn split_csv(line: &str, n: usize) -> Result<Vec<String>, ParseError> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.next_if_eq(&'"').is_some() => field.push('"'),
            ('"', true) => quoted = false,
            ('"', false) if field.trim().is_empty() => quoted = true,
            (',', false) => fields.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    if quoted {
        return Err(ParseError::new(n, "quoted field is not closed on this line"));
    }
    fields.push(field);
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(words: &[Word]) -> Vec<&str> {
        words.iter().map(|w| w.label.as_str()).collect()
    }

    #[test]
    fn lists_with_tabs_spaces_headers_and_silence() {
        let words =
            parse_list("start\tend\tword\r\n0.1\t0.5\thello\r\n0.5\t0.9\t\r\n1 2 good day\n").unwrap();
        assert_eq!(labels(&words), ["hello", "good", "day"]);
        assert_eq!((words[1].start_s, words[2].end_s), (1.0, 2.0));
        let err = parse_list("0 1 a\nzero 1 b\n").unwrap_err();
        assert_eq!(err.line, 2);
        assert!(parse_list("0 1 a\n2 1 b\n").unwrap_err().message.contains("before start"));
    }

    #[test]
    fn mfa_csv_keeps_word_rows_only() {
        let text = "Begin,End,Label,Type,Speaker\n0.0,0.5,\"hello, there\",words,s1\n0.0,0.2,HH,phones,s1\n\
                    0.5,0.9,,words,s1\n";
        let words = parse_csv(text).unwrap();
        assert_eq!(labels(&words), ["hello,", "there"]);
        assert_eq!(words[1].end_s, 0.5);
    }

    #[test]
    fn headerless_layouts() {
        let words = parse_csv("I,i,5.94,6.08\r\nliquefied,<unk>,8.01,8.70\r\n").unwrap();
        assert_eq!(labels(&words), ["I", "liquefied"]);
        assert_eq!(words[1].start_s, 8.01);
        assert_eq!(labels(&parse_csv("0,1,a,words,x\n").unwrap()), ["a"]);
        assert_eq!(labels(&parse_csv("0,1,a\n").unwrap()), ["a"]);
        assert_eq!(parse_csv("a,b\n").unwrap_err().line, 1);
        let err = parse_csv("0,1,a\n0,x,b\n").unwrap_err();
        assert_eq!((err.line, err.message.as_str()), (2, "column 2: 'x' is not a time"));
        assert!(parse_csv("0,1,\"open\n").is_err());
    }
}
