//! Decoding one 30 s window as openai-whisper's `DecodingTask` does with one sample and no
//! timestamps: the prompt `<|startoftranscript|> <|lang|> <|transcribe|> <|notimestamps|>`, the
//! blank and end-of-text suppressed at the first position, the suppressed tokens always, then argmax
//! (temperature 0) or a sample at the temperature, until end of text or half the decoder's positions.
//! Like openai-whisper, language and timestamp tokens are left to the model (the text skips them).

use crate::model::{DecoderState, Whisper};
use crate::tokenizer::Tokenizer;
use crate::Result;
use audio::layers::Mat;
use splitmix::SplitMix64;
use std::io::Write;

/// One window's tokens and openai-whisper's quality figures for them.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// The text tokens (no prompt, no end of text).
    pub tokens: Vec<u32>,
    pub text: String,
    /// Sum of the sampled tokens' log-probabilities (end of text included) over `tokens.len() + 1`.
    pub avg_logprob: f64,
    /// Bytes of the text over its zlib-compressed bytes (repetitive output compresses well).
    pub compression_ratio: f64,
    /// The probability of `<|nospeech|>` after `<|startoftranscript|>` (0 without such a token).
    pub no_speech_prob: f64,
    pub temperature: f32,
}

/// The tokens decoding never samples, and those suppressed at its first position.
#[derive(Debug, Clone, PartialEq)]
pub struct Suppression {
    pub always: Vec<u32>,
    pub at_begin: Vec<u32>,
}

impl Suppression {
    /// The checkpoint's lists (`generation_config.json`), else openai-whisper's blank and end of text at
    /// the start; always with the task and prompt tokens (openai-whisper's `SuppressTokens`).
    pub fn new(tokenizer: &Tokenizer, suppress: Option<&[u32]>, begin: Option<&[u32]>) -> Self {
        let s = &tokenizer.specials;
        let mut always: Vec<u32> = suppress.unwrap_or(&[]).to_vec();
        always.extend([s.translate, s.transcribe, s.sot]);
        always.extend([s.sot_prev, s.sot_lm, s.no_speech].into_iter().flatten());
        let at_begin = begin
            .map(<[u32]>::to_vec)
            .unwrap_or_else(|| tokenizer.blank.into_iter().chain([s.eot]).collect());
        always.sort_unstable();
        always.dedup();
        Self { always, at_begin }
    }
}

/// Decodes one window's audio features (the encoder's output).
pub struct WindowDecoder<'a> {
    pub model: &'a Whisper,
    pub tokenizer: &'a Tokenizer,
    pub suppression: &'a Suppression,
}

impl WindowDecoder<'_> {
    /// The prompt for `language`'s token.
    pub fn prompt(&self, language: u32) -> Vec<u32> {
        let s = &self.tokenizer.specials;
        vec![s.sot, language, s.transcribe, s.no_timestamps]
    }

    /// The most probable language (openai-whisper's `detect_language`): the argmax over language tokens
    /// of the logits after `<|startoftranscript|>`.
    pub fn detect_language(&self, audio: &Mat) -> Result<u32> {
        let s = &self.tokenizer.specials;
        let (logits, _) = self.model.decode(&mut self.model.start(audio), &[s.sot], &[])?;
        let best = s
            .languages
            .iter()
            .map(|&(_, id)| id)
            .max_by(|&a, &b| logits.data[a as usize].total_cmp(&logits.data[b as usize]));
        Ok(best.unwrap_or(s.sot + 1))
    }

    /// One pass at `temperature` (0: greedy); `rng` draws the samples above 0.
    pub fn decode(
        &self,
        audio: &Mat,
        language: u32,
        temperature: f32,
        rng: &mut SplitMix64,
    ) -> Result<Decoded> {
        let s = &self.tokenizer.specials;
        let prompt = self.prompt(language);
        let mut state: DecoderState = self.model.start(audio);
        let (logits, _) = self.model.decode(&mut state, &prompt, &[])?;
        let no_speech_prob = s.no_speech.map_or(0.0, |ns| {
            let mut row = logits.row(0).to_vec();
            audio::layers::softmax(&mut row);
            row[ns as usize] as f64
        });
        let mut last = logits.row(prompt.len() - 1).to_vec();
        let sample_len = self.model.config.max_target_positions / 2;
        let (mut tokens, mut sum_logprob) = (Vec::new(), 0.0f64);
        for i in 0..sample_len {
            self.suppress(&mut last, i == 0);
            let next = pick(&last, temperature, rng);
            sum_logprob += log_softmax_at(&last, next);
            if next == s.eot {
                break;
            }
            tokens.push(next);
            if i + 1 == sample_len || state.len() + 1 >= self.model.config.max_target_positions {
                break;
            }
            let (logits, _) = self.model.decode(&mut state, &[next], &[])?;
            last = logits.data;
        }
        let text = self.tokenizer.text(&tokens);
        let avg_logprob = sum_logprob / (tokens.len() + 1) as f64;
        Ok(Decoded {
            compression_ratio: compression_ratio(&text),
            tokens,
            text,
            avg_logprob,
            no_speech_prob,
            temperature,
        })
    }

    fn suppress(&self, logits: &mut [f32], first: bool) {
        let ids =
            self.suppression.always.iter().chain(if first { &self.suppression.at_begin[..] } else { &[] });
        for &id in ids {
            if let Some(v) = logits.get_mut(id as usize) {
                *v = f32::NEG_INFINITY;
            }
        }
    }
}

/// Argmax (the first of equal maxima, as `torch.argmax`) at temperature 0, else a sample of
/// `softmax(logits / temperature)`.
fn pick(logits: &[f32], temperature: f32, rng: &mut SplitMix64) -> u32 {
    if temperature <= 0.0 {
        let mut best = 0;
        for (i, &v) in logits.iter().enumerate() {
            if v > logits[best] {
                best = i;
            }
        }
        return best as u32;
    }
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let weights: Vec<f64> = logits.iter().map(|&v| (((v - max) / temperature) as f64).exp()).collect();
    let mut target = rng.unit_f64() * weights.iter().sum::<f64>();
    for (i, w) in weights.iter().enumerate() {
        target -= w;
        if target < 0.0 && *w > 0.0 {
            return i as u32;
        }
    }
    weights.iter().rposition(|&w| w > 0.0).unwrap_or(0) as u32
}

fn log_softmax_at(logits: &[f32], at: u32) -> f64 {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
    let sum: f64 = logits.iter().map(|&v| (v as f64 - max).exp()).sum();
    logits[at as usize] as f64 - max - sum.ln()
}

/// `len(text) / len(zlib.compress(text))` in UTF-8 bytes (openai-whisper's measure of repetition).
pub fn compression_ratio(text: &str) -> f64 {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(text.as_bytes()).expect("writing to memory");
    let packed = z.finish().expect("writing to memory");
    text.len() as f64 / packed.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_takes_the_first_maximum_and_samples_follow_the_temperature() {
        let mut rng = SplitMix64::new(1);
        assert_eq!(pick(&[0.0, 3.0, 3.0, f32::NEG_INFINITY], 0.0, &mut rng), 1);
        let logits = [0.0, 2.0, f32::NEG_INFINITY];
        let draws: Vec<u32> = (0..2000).map(|_| pick(&logits, 1.0, &mut rng)).collect();
        assert!(!draws.contains(&2), "a suppressed token is never drawn");
        let ones = draws.iter().filter(|&&t| t == 1).count() as f64 / 2000.0;
        assert!((ones - 2f64.exp() / (1.0 + 2f64.exp())).abs() < 0.03, "{ones}");
    }

    #[test]
    fn repetition_compresses() {
        assert!(compression_ratio(&"the same words again ".repeat(20)) > 2.4);
        assert!(compression_ratio("hello world, this is a sentence.") < 2.4);
        assert!((log_softmax_at(&[0.0, 0.0], 1) + 2f64.ln()).abs() < 1e-12);
    }
}
