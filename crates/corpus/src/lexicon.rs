//! The fixed lexicon: common English words split into syllables, with their lexical stress, and the
//! sound class of each syllable (read from its spelling) that the synthesiser renders.

/// A lexicon entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// The word as the transcript writes it (lower case ASCII).
    pub word: &'static str,
    /// Its syllables, spelled; they concatenate to roughly the word.
    pub syllables: &'static [&'static str],
    /// Index of the stressed syllable; `None` for a function word (never stressed).
    pub stress: Option<usize>,
}

const fn content(word: &'static str, syllables: &'static [&'static str], stress: usize) -> Entry {
    Entry { word, syllables, stress: Some(stress) }
}

const fn function(word: &'static str) -> Entry {
    Entry { word, syllables: std::slice::from_ref(&FUNCTION_SYLLABLE), stress: None }
}

/// Function words are rendered as one reduced syllable; their spelling still picks the vowel.
const FUNCTION_SYLLABLE: &str = "@";

/// Content words: each has one stressed syllable (mostly the first, as in most English words).
pub const CONTENT: [Entry; 32] = [
    content("people", &["peo", "ple"], 0),
    content("morning", &["mor", "ning"], 0),
    content("table", &["ta", "ble"], 0),
    content("garden", &["gar", "den"], 0),
    content("yellow", &["yel", "low"], 0),
    content("music", &["mu", "sic"], 0),
    content("window", &["win", "dow"], 0),
    content("river", &["ri", "ver"], 0),
    content("paper", &["pa", "per"], 0),
    content("doctor", &["doc", "tor"], 0),
    content("beautiful", &["beau", "ti", "ful"], 0),
    content("evening", &["eve", "ning", "ing"], 0),
    content("family", &["fa", "mi", "ly"], 0),
    content("telephone", &["te", "le", "phone"], 0),
    content("country", &["coun", "try"], 0),
    content("silver", &["sil", "ver"], 0),
    content("kitchen", &["kit", "chen"], 0),
    content("basket", &["bas", "ket"], 0),
    content("winter", &["win", "ter"], 0),
    content("summer", &["sum", "mer"], 0),
    content("book", &["book"], 0),
    content("dog", &["dog"], 0),
    content("talk", &["talk"], 0),
    content("cold", &["cold"], 0),
    content("light", &["light"], 0),
    content("time", &["time"], 0),
    content("road", &["road"], 0),
    content("good", &["good"], 0),
    content("today", &["to", "day"], 1),
    content("begin", &["be", "gin"], 1),
    content("return", &["re", "turn"], 1),
    content("remember", &["re", "mem", "ber"], 1),
];

/// Function words: unstressed, one syllable.
pub const FUNCTION: [Entry; 12] = [
    function("the"),
    function("a"),
    function("and"),
    function("to"),
    function("of"),
    function("in"),
    function("it"),
    function("was"),
    function("we"),
    function("is"),
    function("my"),
    function("on"),
];

/// Every word of the lexicon: content words, then function words.
pub fn all_words() -> impl Iterator<Item = &'static Entry> {
    CONTENT.iter().chain(FUNCTION.iter())
}

/// How a syllable begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Onset {
    /// A stop (p t k b d g c): a closure, then a noise burst.
    Stop,
    /// A fricative (s f h v z, "ph", "ch"): a stretch of noise.
    Fricative,
    /// A sonorant (m n l r w y) or a vowel: voicing starts at once.
    Sonorant,
}

/// Five vowel qualities with their first three formants, Hz.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vowel {
    A,
    E,
    I,
    O,
    U,
}

impl Vowel {
    /// (F1, F2, F3) in Hz, average adult values.
    pub fn formants_hz(self) -> [f64; 3] {
        match self {
            Vowel::A => [750.0, 1250.0, 2600.0],
            Vowel::E => [500.0, 1800.0, 2600.0],
            Vowel::I => [320.0, 2300.0, 3000.0],
            Vowel::O => [500.0, 900.0, 2500.0],
            Vowel::U => [350.0, 850.0, 2300.0],
        }
    }
}

/// The onset class and vowel of a spelled syllable (for a function word's reduced syllable, of the
/// word's spelling).
pub fn sounds(spelling: &str) -> (Onset, Vowel) {
    let s = spelling.as_bytes();
    let onset = match s.first() {
        _ if spelling.starts_with("ph") || spelling.starts_with("ch") => Onset::Fricative,
        Some(b'p' | b't' | b'k' | b'b' | b'd' | b'g' | b'c') => Onset::Stop,
        Some(b's' | b'f' | b'h' | b'v' | b'z') => Onset::Fricative,
        _ => Onset::Sonorant,
    };
    let vowel = match s.iter().find(|c| b"aeiouy".contains(c)) {
        Some(b'a') => Vowel::A,
        Some(b'e') => Vowel::E,
        Some(b'i' | b'y') => Vowel::I,
        Some(b'o') => Vowel::O,
        _ => Vowel::U,
    };
    (onset, vowel)
}

/// The spelling whose sounds a syllable of `entry` is rendered with.
pub fn syllable_spelling(entry: &Entry, k: usize) -> &'static str {
    match entry.stress {
        Some(_) => entry.syllables[k],
        None => entry.word,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_are_well_formed_and_unique() {
        let mut words: Vec<&str> = all_words().map(|e| e.word).collect();
        for e in all_words() {
            assert!(!e.syllables.is_empty(), "{}", e.word);
            assert!(e.stress.is_none_or(|s| s < e.syllables.len()), "{}", e.word);
            assert!(e.word.bytes().all(|b| b.is_ascii_lowercase()), "{}", e.word);
        }
        let n = words.len();
        words.sort();
        words.dedup();
        assert_eq!(words.len(), n, "duplicate words");
    }

    #[test]
    fn sounds_follow_the_spelling() {
        assert_eq!(sounds("peo"), (Onset::Stop, Vowel::E));
        assert_eq!(sounds("sum"), (Onset::Fricative, Vowel::U));
        assert_eq!(sounds("phone"), (Onset::Fricative, Vowel::O));
        assert_eq!(sounds("mor"), (Onset::Sonorant, Vowel::O));
        assert_eq!(sounds("the").0, Onset::Stop);
        assert_eq!(sounds("a"), (Onset::Sonorant, Vowel::A));
    }
}
