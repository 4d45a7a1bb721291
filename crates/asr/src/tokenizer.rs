//! Whisper's tokenizer, decoding side, from a Hugging Face `tokenizer.json`: byte-level BPE pieces
//! (GPT-2's byte alphabet), Whisper's special tokens among the added tokens. Decoding never needs the
//! merges; the few encodings decoding needs (the blank) are looked up whole.

use crate::{Error, Result};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

#[derive(Deserialize)]
struct File {
    #[serde(default)]
    added_tokens: Vec<Added>,
    model: Model,
}

#[derive(Deserialize)]
struct Added {
    id: u32,
    content: String,
}

#[derive(Deserialize)]
struct Model {
    #[serde(rename = "type", default)]
    kind: Option<String>,
    vocab: HashMap<String, u32>,
}

/// The ids of Whisper's special tokens.
#[derive(Debug, Clone, PartialEq)]
pub struct Specials {
    pub eot: u32,
    pub sot: u32,
    pub translate: u32,
    pub transcribe: u32,
    pub sot_lm: Option<u32>,
    pub sot_prev: Option<u32>,
    pub no_speech: Option<u32>,
    pub no_timestamps: u32,
    /// The first timestamp token (`<|0.00|>`); every id from it on is a timestamp.
    pub timestamp_begin: u32,
    /// Language codes and their tokens, in id order (`en` → `<|en|>`).
    pub languages: Vec<(String, u32)>,
}

/// Token ids → bytes, and Whisper's special tokens.
#[derive(Debug, Clone)]
pub struct Tokenizer {
    /// Per id: its bytes (a special token: its text).
    pieces: Vec<Vec<u8>>,
    pub specials: Specials,
    /// The token of a lone space (`Ġ`), suppressed at the first sampled position.
    pub blank: Option<u32>,
}

impl Tokenizer {
    /// Reads `tokenizer.json`; `vocab_size` is the model's, which every id must fit.
    pub fn read(path: &Path, vocab_size: usize) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => Error::tokenizer(
                path,
                "no tokenizer.json beside the model (Hugging Face Whisper folders carry one)",
            ),
            _ => Error::Io { path: path.to_owned(), source },
        })?;
        let file: File = serde_json::from_str(&text)
            .map_err(|e| Error::tokenizer(path, format!("line {}: not a tokenizer.json: {e}", e.line())))?;
        Self::from_file(file, vocab_size).map_err(|what| Error::tokenizer(path, what))
    }

    fn from_file(file: File, vocab_size: usize) -> std::result::Result<Self, String> {
        if file.model.kind.as_deref().is_some_and(|k| k != "BPE") {
            return Err(format!(
                "a {} tokenizer; Whisper's is byte-level BPE",
                file.model.kind.unwrap_or_default()
            ));
        }
        let byte_of = unicode_to_byte();
        let mut pieces = vec![Vec::new(); vocab_size];
        let mut names = HashMap::new();
        let mut place = |id: u32, bytes: Vec<u8>, what: &str| {
            let slot = pieces.get_mut(id as usize).ok_or_else(|| {
                format!("token {what} has id {id}, beyond the model's vocabulary of {vocab_size}: the tokenizer is not this model's")
            })?;
            *slot = bytes;
            Ok::<_, String>(())
        };
        for (piece, &id) in &file.model.vocab {
            let bytes: Option<Vec<u8>> = piece.chars().map(|c| byte_of.get(&c).copied()).collect();
            place(id, bytes.unwrap_or_else(|| piece.as_bytes().to_vec()), piece)?;
            if piece.starts_with("<|") {
                names.insert(piece.clone(), id);
            }
        }
        for added in &file.added_tokens {
            place(added.id, added.content.as_bytes().to_vec(), &added.content)?;
            names.insert(added.content.clone(), added.id);
        }
        let specials = specials(&names)?;
        let blank = file.model.vocab.get("Ġ").copied();
        Ok(Self { pieces, specials, blank })
    }

    /// Whether `id` is a special token (end of text, a language, a timestamp, …).
    pub fn is_special(&self, id: u32) -> bool {
        id >= self.specials.eot
    }

    /// The bytes of `tokens` (special tokens as their text).
    pub fn bytes(&self, tokens: &[u32]) -> Vec<u8> {
        tokens
            .iter()
            .flat_map(|&t| self.pieces.get(t as usize).map_or(&[][..], Vec::as_slice))
            .copied()
            .collect()
    }

    /// The text of the ordinary tokens among `tokens` (invalid UTF-8 as U+FFFD).
    pub fn text(&self, tokens: &[u32]) -> String {
        let ordinary: Vec<u32> = tokens.iter().copied().filter(|&t| !self.is_special(t)).collect();
        String::from_utf8_lossy(&self.bytes(&ordinary)).into_owned()
    }

    /// The token of a language code (`en`).
    pub fn language(&self, code: &str) -> Option<u32> {
        self.specials.languages.iter().find(|(c, _)| c == code).map(|&(_, id)| id)
    }
}

fn specials(names: &HashMap<String, u32>) -> std::result::Result<Specials, String> {
    let get = |name: &str| names.get(name).copied();
    let need = |name: &str| get(name).ok_or_else(|| format!("no {name} token: not a Whisper tokenizer"));
    let (sot, translate, no_timestamps) =
        (need("<|startoftranscript|>")?, need("<|translate|>")?, need("<|notimestamps|>")?);
    let mut languages: Vec<(String, u32)> = names
        .iter()
        .filter(|&(_, &id)| id > sot && id < translate)
        .filter_map(|(name, &id)| Some((name.strip_prefix("<|")?.strip_suffix("|>")?.to_string(), id)))
        .collect();
    languages.sort_by_key(|&(_, id)| id);
    Ok(Specials {
        eot: need("<|endoftext|>")?,
        sot,
        translate,
        transcribe: need("<|transcribe|>")?,
        sot_lm: get("<|startoflm|>"),
        sot_prev: get("<|startofprev|>"),
        no_speech: get("<|nospeech|>").or_else(|| get("<|nocaptions|>")),
        no_timestamps,
        timestamp_begin: get("<|0.00|>").unwrap_or(no_timestamps + 1),
        languages,
    })
}

/// GPT-2's byte-level alphabet, reversed: printable bytes stand for themselves, the other bytes for
/// the characters from U+0100 on, in byte order.
fn unicode_to_byte() -> HashMap<char, u8> {
    let printable = |b: u8| matches!(b, b'!'..=b'~' | 0xA1..=0xAC | 0xAE..=0xFF);
    let mut next = 256u32;
    (0..=255u8)
        .map(|b| {
            let c = if printable(b) {
                char::from(b)
            } else {
                next += 1;
                char::from_u32(next - 1).expect("below the surrogates")
            };
            (c, b)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_byte_alphabet_is_gpt2s() {
        let map = unicode_to_byte();
        assert_eq!(map.len(), 256);
        assert_eq!(map[&'Ġ'], b' ');
        assert_eq!(map[&'Ċ'], b'\n');
        assert_eq!(map[&'a'], b'a');
    }

    #[test]
    fn a_tokenizer_without_whisper_tokens_is_refused() {
        let file: File = serde_json::from_str(r#"{"model": {"type": "BPE", "vocab": {"a": 0}}}"#).unwrap();
        let err = Tokenizer::from_file(file, 10).unwrap_err();
        assert!(err.contains("not a Whisper tokenizer"), "{err}");
        let file: File = serde_json::from_str(r#"{"model": {"type": "BPE", "vocab": {"a": 12}}}"#).unwrap();
        assert!(Tokenizer::from_file(file, 10).unwrap_err().contains("beyond the model's vocabulary"));
    }
}
