//! Praat TextGrid, text formats: the long ("key = value") and the short (values only) format read by
//! one tokeniser, since both carry the same values in the same order. Key names, `[n]` indices and
//! `!` comments are skipped; what is left is numbers, "strings" (with `""` for a quote, possibly
//! spanning lines) and `<flags>`.

use crate::words::{check_span, split_interval};
use crate::{ParseError, Word};

/// One tier of a TextGrid.
#[derive(Debug, Clone, PartialEq)]
pub struct Tier {
    pub name: String,
    /// `(start_s, end_s, label, line)` for an IntervalTier; a TextTier (points) has none.
    pub intervals: Vec<(f64, f64, String, usize)>,
    pub is_point_tier: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TextGrid {
    pub xmin_s: f64,
    pub xmax_s: f64,
    pub tiers: Vec<Tier>,
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Num(f64),
    Str(String),
    Flag(String),
}

/// Reads a TextGrid (long or short text format).
pub fn parse(text: &str) -> Result<TextGrid, ParseError> {
    let mut p = Parser { tokens: tokenise(text)?, pos: 0 };
    let file_type = p.string("the file type")?;
    if !file_type.starts_with("ooTextFile") {
        return Err(ParseError::new(
            1,
            format!("file type \"{file_type}\" (only Praat text files are read)"),
        ));
    }
    let class = p.string("the object class")?;
    if class != "TextGrid" {
        return Err(ParseError::new(p.line(), format!("object class \"{class}\", expected \"TextGrid\"")));
    }
    let (xmin_s, xmax_s) = (p.number("xmin")?, p.number("xmax")?);
    let n_tiers = match p.next("tiers? <exists>")? {
        (Token::Flag(f), _) if f == "exists" => p.count("the number of tiers")?,
        (Token::Flag(f), _) if f == "absent" => 0,
        (t, line) => {
            return Err(ParseError::new(line, format!("expected <exists> or <absent>, found {t:?}")))
        }
    };
    let tiers = (0..n_tiers).map(|_| p.tier()).collect::<Result<_, _>>()?;
    Ok(TextGrid { xmin_s, xmax_s, tiers })
}

struct Parser {
    tokens: Vec<(Token, usize)>,
    pos: usize,
}

impl Parser {
    fn line(&self) -> usize {
        self.tokens.get(self.pos.saturating_sub(1)).map_or(1, |t| t.1)
    }

    fn next(&mut self, what: &str) -> Result<(Token, usize), ParseError> {
        let t = self.tokens.get(self.pos).cloned();
        self.pos += 1;
        t.ok_or_else(|| ParseError::new(self.line(), format!("file ends where {what} was expected")))
    }

    fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        match self.next(what)? {
            (Token::Num(x), _) => Ok(x),
            (t, line) => Err(ParseError::new(line, format!("expected a number for {what}, found {t:?}"))),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, ParseError> {
        let x = self.number(what)?;
        if x < 0.0 || x.fract() != 0.0 || x > 1e9 {
            return Err(ParseError::new(self.line(), format!("{what} must be a whole number, found {x}")));
        }
        Ok(x as usize)
    }

    fn string(&mut self, what: &str) -> Result<String, ParseError> {
        match self.next(what)? {
            (Token::Str(s), _) => Ok(s),
            (t, line) => Err(ParseError::new(line, format!("expected a \"string\" for {what}, found {t:?}"))),
        }
    }

    fn tier(&mut self) -> Result<Tier, ParseError> {
        let class = self.string("the tier class")?;
        let class_line = self.line();
        let name = self.string("the tier name")?;
        let (_xmin, _xmax) = (self.number("the tier xmin")?, self.number("the tier xmax")?);
        let n = self.count("the number of intervals")?;
        match class.as_str() {
            "IntervalTier" => {
                // Each interval is three tokens: the count alone never decides the allocation.
                let mut intervals = Vec::with_capacity(n.min(self.tokens.len().saturating_sub(self.pos) / 3));
                for _ in 0..n {
                    let start = self.number("an interval's xmin")?;
                    let line = self.line();
                    let end = self.number("an interval's xmax")?;
                    check_span(start, end, line)?;
                    intervals.push((start, end, self.string("an interval's text")?, line));
                }
                Ok(Tier { name, intervals, is_point_tier: false })
            }
            "TextTier" => {
                for _ in 0..n {
                    self.number("a point's time")?;
                    self.string("a point's mark")?;
                }
                Ok(Tier { name, intervals: Vec::new(), is_point_tier: true })
            }
            other => Err(ParseError::new(class_line, format!("unknown tier class \"{other}\""))),
        }
    }
}

fn tokenise(text: &str) -> Result<Vec<(Token, usize)>, ParseError> {
    let mut tokens = Vec::new();
    let mut chars = text.chars().peekable();
    let mut line = 1;
    while let Some(c) = chars.next() {
        match c {
            '\n' => line += 1,
            c if c.is_whitespace() || c == '=' || c == ':' || c == '\u{feff}' => {}
            '!' => while chars.next_if(|&c| c != '\n').is_some() {},
            '[' => {
                while chars.next_if(|&c| c != ']' && c != '\n').is_some() {}
                chars.next_if_eq(&']');
            }
            '"' => {
                let start = line;
                let mut s = String::new();
                loop {
                    match chars.next() {
                        None => return Err(ParseError::new(start, "string is not closed by '\"'")),
                        Some('"') if chars.next_if_eq(&'"').is_some() => s.push('"'),
                        Some('"') => break,
                        Some(c) => {
                            line += usize::from(c == '\n');
                            s.push(c);
                        }
                    }
                }
                tokens.push((Token::Str(s.replace("\r\n", "\n")), start));
            }
            '<' => {
                let mut flag = String::new();
                while let Some(c) = chars.next_if(|&c| c != '>' && c != '\n') {
                    flag.push(c);
                }
                if chars.next_if_eq(&'>').is_none() {
                    return Err(ParseError::new(line, format!("flag <{flag} is not closed by '>'")));
                }
                tokens.push((Token::Flag(flag), line));
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut s = String::from(c);
                while let Some(c) = chars.next_if(|c| !c.is_whitespace() && *c != '!') {
                    s.push(c);
                }
                let x =
                    s.parse::<f64>().map_err(|_| ParseError::new(line, format!("'{s}' is not a number")))?;
                tokens.push((Token::Num(x), line));
            }
            c if c.is_alphabetic() => {
                while chars.next_if(|c| c.is_alphanumeric() || matches!(c, '_' | '?' | '.')).is_some() {}
            }
            c => return Err(ParseError::new(line, format!("unexpected character '{c}'"))),
        }
    }
    Ok(tokens)
}

/// Tier names used for words when no tier is named: `words` (MFA), `word` (praatio), and MFA's
/// multi-speaker `<speaker> - words`.
fn is_word_tier(name: &str) -> bool {
    let n = name.trim().to_lowercase();
    n == "words" || n == "word" || n.ends_with(" - words")
}

/// The words of the chosen tier(s): `tier` by name (exact, then ignoring case), or every word tier
/// (see [`is_word_tier`]; several speakers' tiers are merged). An interval with several words (an
/// utterance tier) is split, its time shared by character length. Returns the words and the tier names.
pub fn words(grid: &TextGrid, tier: Option<&str>) -> Result<(Vec<Word>, Vec<String>), ParseError> {
    let chosen: Vec<&Tier> = match tier {
        Some(name) => {
            let exact = grid.tiers.iter().find(|t| t.name == name);
            let t = exact.or_else(|| grid.tiers.iter().find(|t| t.name.eq_ignore_ascii_case(name)));
            vec![t.ok_or_else(|| ParseError::new(0, format!("no tier named \"{name}\"; {}", describe(grid))))?]
        }
        None => grid.tiers.iter().filter(|t| !t.is_point_tier && is_word_tier(&t.name)).collect(),
    };
    if chosen.is_empty() {
        let message = format!("no \"words\" or \"word\" tier; {}", describe(grid));
        return Err(ParseError::unresolved(message, "tier"));
    }
    if let Some(t) = chosen.iter().find(|t| t.is_point_tier) {
        return Err(ParseError::new(
            0,
            format!("tier \"{}\" is a point tier (TextTier), not intervals", t.name),
        ));
    }
    let words = chosen
        .iter()
        .flat_map(|t| t.intervals.iter())
        .flat_map(|(s, e, label, line)| split_interval(*s, *e, label, *line))
        .collect();
    Ok((words, chosen.iter().map(|t| t.name.clone()).collect()))
}

fn describe(grid: &TextGrid) -> String {
    let list: Vec<String> = grid
        .tiers
        .iter()
        .map(|t| {
            let kind = if t.is_point_tier {
                "points".to_string()
            } else {
                format!("{} intervals", t.intervals.len())
            };
            format!("\"{}\" ({kind})", t.name)
        })
        .collect();
    if list.is_empty() {
        "the file has no tiers".into()
    } else {
        format!("the tiers are {}", list.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0.5\n2\n<exists>\n2\n\
        \"IntervalTier\"\n\"words\"\n0.5\n2\n3\n0.5\n1\n\"\"\n1\n1.5\n\"say \"\"hi\"\"\"\n1.5\n2\n\"two words\"\n\
        \"TextTier\"\n\"pitch\"\n0.5\n2\n1\n0.7\n\"p\"\n";

    #[test]
    fn short_format_with_quotes_point_tier_and_utterances() {
        let grid = parse(SHORT).unwrap();
        assert_eq!((grid.xmin_s, grid.tiers.len()), (0.5, 2));
        assert!(grid.tiers[1].is_point_tier);
        let (words, tiers) = words(&grid, None).unwrap();
        assert_eq!(tiers, ["words"]);
        let labels: Vec<&str> = words.iter().map(|w| w.label.as_str()).collect();
        assert_eq!(labels, ["say", "\"hi\"", "two", "words"]);
        assert_eq!((words[2].start_s, words[3].end_s), (1.5, 2.0));
        assert_eq!(words[0].line, 16);
    }

    /// Found by `fuzz/transcript_parse`: a tier declaring 10⁹ intervals reserved 48 GB before reading one.
    #[test]
    fn a_huge_interval_count_is_an_error_not_an_allocation() {
        let grid = SHORT.replacen("\n3\n0.5\n1\n", "\n1000000000\n0.5\n1\n", 1);
        let err = parse(&grid).unwrap_err();
        assert!(err.message.contains("an interval's xmin"), "{}", err.message);
    }

    #[test]
    fn long_format_matches_short_format() {
        let long = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\nxmin = 0.5 \nxmax = 2 \n\
            tiers? <exists> \nsize = 1 \nitem []: \n    item [1]:\n        class = \"IntervalTier\" \n\
            name = \"word\" \n        xmin = 0.5 \n        xmax = 2 \n        intervals: size = 1 \n\
            intervals [1]:\n            xmin = 0.5 \n            xmax = 2 \n            text = \"hello\" \n";
        let (words, tiers) = words(&parse(long).unwrap(), None).unwrap();
        assert_eq!(tiers, ["word"]);
        assert_eq!(words, [Word { start_s: 0.5, end_s: 2.0, label: "hello".into(), line: 15 }]);
    }

    #[test]
    fn missing_word_tier_lists_the_tiers() {
        let grid = parse(&SHORT.replace("\"words\"", "\"michael\"")).unwrap();
        let err = words(&grid, None).unwrap_err().message;
        assert!(err.contains("\"michael\" (3 intervals)") && err.contains("\"pitch\" (points)"), "{err}");
        assert!(words(&grid, Some("MICHAEL")).is_ok());
        assert!(words(&grid, Some("pitch")).unwrap_err().message.contains("point tier"));
    }

    #[test]
    fn malformed_files_name_the_line() {
        let err = parse(&SHORT.replace("1.5\n2\n\"two", "1.5\n2x\n\"two")).unwrap_err();
        assert_eq!(err.line, 20, "{err:?}");
        let err = parse(&SHORT[..SHORT.len() - 4]).unwrap_err();
        assert!(err.message.contains("file ends"), "{err:?}");
        let err = parse(&SHORT.replace("1\n1.5\n\"say", "1.6\n1.5\n\"say")).unwrap_err();
        assert!(err.message.contains("before start"), "{err:?}");
    }
}
