//! Timing: words from the lexicon arranged into phrases and syllables on the sample grid.
//!
//! A phrase is 2–4 *accent groups*: a content word (whose stressed syllable is a beat) followed by 0–2
//! function words, so 1–4 unstressed syllables separate consecutive stresses. A phrase opens with an
//! initially stressed word, so every phrase starts on a beat. Stressed syllables are longer and begin
//! with a short silent closure; the phrase-final syllable is lengthened; silences separate phrases.
//! Every time is a whole number of samples at [`SAMPLE_RATE_HZ`].

use crate::lexicon::{self, Entry, Onset, Vowel};
use crate::rng::Rng;
use crate::style::Prosody;

/// Audio sample rate, Hz.
pub const SAMPLE_RATE_HZ: u32 = 16_000;

/// Base durations (before the emotion's tempo), seconds.
const UNSTRESSED_S: f64 = 0.15;
const STRESSED_S: f64 = 0.26;
const CLOSURE_S: f64 = 0.06;
const STOP_BURST_S: f64 = 0.015;
const FRICATIVE_S: f64 = 0.06;
const SOFT_ONSET_S: f64 = 0.04;
const FINAL_LENGTHENING: f64 = 1.3;
/// Silence before the first phrase and the least after the last one, seconds.
const LEAD_IN_S: (f64, f64) = (0.4, 0.8);
const TAIL_S: f64 = 0.4;

/// One syllable on the sample grid: `start ≤ noise_start ≤ voice_start < end` (samples).
///
/// `start..noise_start` is the closure silence of a stressed syllable (empty otherwise),
/// `noise_start..voice_start` the consonant (burst, frication, or a soft onset of an unstressed
/// syllable), `voice_start..end` the vowel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Syllable {
    pub start: usize,
    pub noise_start: usize,
    pub voice_start: usize,
    pub end: usize,
    pub onset: Onset,
    pub vowel: Vowel,
    pub stressed: bool,
    /// Index of the phrase in [`Utterance::phrases`].
    pub phrase: usize,
}

impl Syllable {
    /// The acoustic onset, samples: where the consonant release or the vowel begins after the closure.
    pub fn onset_sample(&self) -> usize {
        self.noise_start
    }
}

/// A word with its time span, samples.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedWord {
    pub word: &'static str,
    pub start: usize,
    pub end: usize,
}

/// A planned utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct Utterance {
    /// Total length, samples.
    pub samples: usize,
    pub words: Vec<TimedWord>,
    pub syllables: Vec<Syllable>,
    /// Sample span of each phrase (first syllable start .. last syllable end).
    pub phrases: Vec<(usize, usize)>,
}

impl Utterance {
    /// Onset samples of the stressed syllables: the ground-truth beats.
    pub fn stress_samples(&self) -> Vec<usize> {
        self.syllables.iter().filter(|s| s.stressed).map(Syllable::onset_sample).collect()
    }
}

/// Seconds → samples (rounded).
pub fn to_samples(seconds: f64) -> usize {
    (seconds * SAMPLE_RATE_HZ as f64).round().max(0.0) as usize
}

/// Samples → seconds.
pub fn to_seconds(samples: usize) -> f64 {
    samples as f64 / SAMPLE_RATE_HZ as f64
}

/// Plans `duration_s` seconds of speech with `prosody`'s tempo and pauses; phrases are added while
/// they fit before the tail silence.
pub fn plan(duration_s: f64, prosody: &Prosody, rng: &mut Rng) -> Utterance {
    let samples = to_samples(duration_s);
    let mut u = Utterance { samples, words: Vec::new(), syllables: Vec::new(), phrases: Vec::new() };
    let mut cursor = to_samples(rng.range(LEAD_IN_S.0, LEAD_IN_S.1) * prosody.tempo);
    let limit = samples.saturating_sub(to_samples(TAIL_S));
    loop {
        let phrase = phrase_words(rng);
        let Some(end) = place_phrase(&mut u, &phrase, cursor, limit, prosody.tempo, rng) else { break };
        cursor = end + to_samples(rng.range(prosody.pause_s.0, prosody.pause_s.1) * prosody.tempo);
    }
    u
}

/// The words of one phrase: 2–4 accent groups, the first opening on its stressed syllable.
fn phrase_words(rng: &mut Rng) -> Vec<&'static Entry> {
    let groups = 2 + rng.index(3);
    let mut words = Vec::new();
    for g in 0..groups {
        let word = loop {
            let e = &lexicon::CONTENT[rng.index(lexicon::CONTENT.len())];
            if g > 0 || e.stress == Some(0) {
                break e;
            }
        };
        words.push(word);
        let unstressed_after = word.syllables.len() - 1 - word.stress.unwrap_or(0);
        let target = 1 + rng.index(3);
        for _ in unstressed_after..target.min(unstressed_after + 2) {
            words.push(&lexicon::FUNCTION[rng.index(lexicon::FUNCTION.len())]);
        }
    }
    words
}

/// Lays `phrase` out from sample `start`; returns its end, or `None` (adding nothing) when it would
/// pass `limit`.
fn place_phrase(
    u: &mut Utterance,
    phrase: &[&'static Entry],
    start: usize,
    limit: usize,
    tempo: f64,
    rng: &mut Rng,
) -> Option<usize> {
    let index = u.phrases.len();
    let (mut words, mut syllables) = (Vec::new(), Vec::new());
    let mut cursor = start;
    let last_word = phrase.len() - 1;
    for (w, entry) in phrase.iter().enumerate() {
        let word_start = cursor;
        for k in 0..entry.syllables.len() {
            let final_syllable = w == last_word && k + 1 == entry.syllables.len();
            let s = syllable(entry, k, final_syllable, cursor, tempo, index, rng);
            cursor = s.end;
            syllables.push(s);
        }
        words.push(TimedWord { word: entry.word, start: word_start, end: cursor });
    }
    if cursor > limit {
        return None;
    }
    u.words.extend(words);
    u.syllables.extend(syllables);
    u.phrases.push((start, cursor));
    Some(cursor)
}

/// Syllable `k` of `entry` from sample `start`, in phrase number `phrase`.
fn syllable(
    entry: &Entry,
    k: usize,
    final_syllable: bool,
    start: usize,
    tempo: f64,
    phrase: usize,
    rng: &mut Rng,
) -> Syllable {
    let stressed = entry.stress == Some(k);
    let (onset, vowel) = lexicon::sounds(lexicon::syllable_spelling(entry, k));
    let jitter = rng.range(0.9, 1.1) * tempo;
    let base = if stressed { STRESSED_S } else { UNSTRESSED_S };
    let length = base * jitter * if final_syllable { FINAL_LENGTHENING } else { 1.0 };
    let closure = if stressed { CLOSURE_S * tempo } else { 0.0 };
    let consonant = match (stressed, onset) {
        (true, Onset::Stop) => STOP_BURST_S,
        (true, Onset::Fricative) => FRICATIVE_S * tempo,
        (true, Onset::Sonorant) => STOP_BURST_S,
        (false, _) => SOFT_ONSET_S * tempo,
    };
    let noise_start = start + to_samples(closure);
    let voice_start = noise_start + to_samples(consonant);
    let end = voice_start + to_samples(length).max(1);
    Syllable { start, noise_start, voice_start, end, onset, vowel, stressed, phrase }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::style::{Emotion, Style};

    #[test]
    fn phrases_fill_the_take_and_start_on_a_beat() {
        let prosody = Emotion::Neutral.prosody();
        let u = plan(20.0, &prosody, &mut Rng::new(3, 0));
        assert_eq!(u.samples, 320_000);
        assert!(u.phrases.len() >= 4, "{} phrases", u.phrases.len());
        assert!(u.phrases.last().unwrap().1 + to_samples(TAIL_S) <= u.samples);
        for (p, &(start, _)) in u.phrases.iter().enumerate() {
            let first = u.syllables.iter().find(|s| s.phrase == p).unwrap();
            assert!(first.stressed && first.start == start, "phrase {p}");
        }
        for pair in u.syllables.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            assert!(a.start <= a.noise_start && a.noise_start <= a.voice_start && a.voice_start < a.end);
            assert!(a.end <= b.start);
        }
        // Stresses are separated by unstressed syllables: at least 0.3 s apart, mostly under 1.6 s.
        let beats = u.stress_samples();
        assert!(beats.windows(2).all(|w| to_seconds(w[1] - w[0]) > 0.3));
        let stressed = u.syllables.iter().filter(|s| s.stressed).count();
        assert!(stressed * 2 < u.syllables.len(), "{stressed} of {}", u.syllables.len());
    }

    #[test]
    fn words_cover_their_syllables_and_tempo_slows_speech() {
        let u = plan(30.0, &Emotion::Neutral.prosody(), &mut Rng::new(5, 0));
        let syllables: usize = u.words.iter().map(|w| lexicon_entry(w.word).syllables.len()).sum();
        assert_eq!(syllables, u.syllables.len());
        let slow = plan(30.0, &Emotion::Sad.prosody(), &mut Rng::new(5, 0));
        let rate = |u: &Utterance| u.syllables.len() as f64;
        assert!(rate(&slow) < rate(&u) * 0.9, "{} vs {}", rate(&slow), rate(&u));
    }

    fn lexicon_entry(word: &str) -> &'static Entry {
        lexicon::all_words().find(|e| e.word == word).unwrap()
    }
}
