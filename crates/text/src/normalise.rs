//! Word normalisation as OHGesture prepared its transcripts for the aligner
//! (`ZeroEGGSProcessing/data_full/train/process_txt_vocabulary.py`: `contractions.fix`, then a regex
//! for the suffixes left over), followed by the lower case its `word2vec.py` looked words up in.

/// Contractions that no suffix rule gets right (the irregular entries of the `contractions` package).
const IRREGULAR: &[(&str, &str)] = &[
    ("won't", "will not"),
    ("can't", "cannot"),
    ("shan't", "shall not"),
    ("ain't", "are not"),
    ("let's", "let us"),
    ("y'all", "you all"),
    ("y'know", "you know"),
    ("ma'am", "madam"),
    ("o'clock", "of the clock"),
    ("'cause", "because"),
    ("'em", "them"),
    ("'til", "until"),
];

/// The regular suffixes: `process_txt_vocabulary.py`'s table plus `'ll`, which `contractions.fix`
/// expands. Like the peers, `'s` always becomes "is" (so a possessive "daughter's" is "daughter is").
const SUFFIXES: &[(&str, &str)] = &[
    ("n't", " not"),
    ("'ll", " will"),
    ("'re", " are"),
    ("'ve", " have"),
    ("'s", " is"),
    ("'m", " am"),
    ("'d", " would"),
];

/// Normalises a piece of text into lower-case words:
///
/// 1. split on white space; typographic apostrophes (’ ‘ ʼ) become `'`;
/// 2. lower case (Unicode);
/// 3. punctuation around the word goes (`"Hello,"` → `hello`, `said.` → `said`);
/// 4. contractions are expanded: the irregular ones by table (`can't` → `cannot`, `won't` → `will
///    not`), then the suffixes `n't 'll 're 've 's 'm 'd` (`i'm` → `i am`, `doesn't` → `does not`);
/// 5. punctuation inside a word separates words (`governor-general` → `governor general`), except an
///    apostrophe between letters (`rock'n'roll` stays); any other apostrophe is dropped.
///
/// Letters and digits of any script are kept (`naïve`, `日本`, `2023`).
pub fn normalise(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for token in text.split_whitespace() {
        let token: String =
            token.chars().map(|c| if matches!(c, '’' | '‘' | 'ʼ') { '\'' } else { c }).collect();
        let token = token.to_lowercase();
        let core = token.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'');
        for part in expand(core).split_whitespace() {
            out.extend(split_punctuation(part));
        }
    }
    out
}

fn expand(word: &str) -> String {
    let trimmed = word.trim_end_matches('\'');
    if let Some((_, full)) = IRREGULAR.iter().find(|(short, _)| *short == trimmed) {
        return (*full).to_string();
    }
    for (suffix, full) in SUFFIXES {
        if let Some(stem) = trimmed.strip_suffix(suffix).filter(|s| s.chars().any(char::is_alphanumeric)) {
            return format!("{stem}{full}");
        }
    }
    trimmed.to_string()
}

fn split_punctuation(word: &str) -> Vec<String> {
    let chars: Vec<char> = word.chars().collect();
    let mut parts = vec![String::new()];
    for (i, &c) in chars.iter().enumerate() {
        let inner_apostrophe = c == '\''
            && i > 0
            && chars[i - 1].is_alphabetic()
            && chars.get(i + 1).is_some_and(|n| n.is_alphabetic());
        if c.is_alphanumeric() || inner_apostrophe {
            parts.last_mut().expect("never empty").push(c);
        } else if c != '\'' && !parts.last().expect("never empty").is_empty() {
            parts.push(String::new());
        }
    }
    parts.retain(|p| !p.is_empty());
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn n(s: &str) -> Vec<String> {
        normalise(s)
    }

    #[test]
    fn contractions_like_the_peers() {
        assert_eq!(n("I'm"), ["i", "am"]);
        assert_eq!(n("doesn't"), ["does", "not"]);
        assert_eq!(n("Can't"), ["cannot"]);
        assert_eq!(n("won’t"), ["will", "not"]);
        assert_eq!(n("i'll"), ["i", "will"]);
        assert_eq!(n("it's"), ["it", "is"]);
        assert_eq!(n("daughter's"), ["daughter", "is"]);
        assert_eq!(n("we've they're he'd"), ["we", "have", "they", "are", "he", "would"]);
    }

    #[test]
    fn punctuation_and_case() {
        assert_eq!(n("Nice to meet you all, this"), ["nice", "to", "meet", "you", "all", "this"]);
        assert_eq!(n("\"said.\""), ["said"]);
        assert_eq!(n("Governor-General"), ["governor", "general"]);
        assert_eq!(n("DiffuseStyleGesture+ 2023 video."), ["diffusestylegesture", "2023", "video"]);
        assert_eq!(n("rock'n'roll 'quoted'"), ["rock'n'roll", "quoted"]);
        assert_eq!(n("Naïve Zürich 日本 -- ..."), ["naïve", "zürich", "日本"]);
    }
}
