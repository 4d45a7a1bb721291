//! Whole recordings, as openai-whisper's `transcribe` with `word_timestamps=True`,
//! `without_timestamps=True` and `condition_on_previous_text=False`: 30 s windows from a seek
//! position; each window decoded with temperature fallback; a window judged silent skipped; each
//! segment's words timed by [`crate::timing`]; the next window starting where the last word ended.

use crate::config::{GenerationConfig, ModelFiles, WhisperConfig};
use crate::decode::{Decoded, Suppression, WindowDecoder};
use crate::mel::{LogMel, FRAMES_PER_S, HOP, SAMPLE_RATE_HZ};
use crate::model::Whisper;
use crate::timing::{alignment_matrix, find_alignment, segment_words, WordTiming};
use crate::tokenizer::Tokenizer;
use crate::{Error, Result};
use audio::layers::softmax;
use splitmix::{SplitMix64, STREAM};
use std::path::{Path, PathBuf};

/// How to decode; the defaults are openai-whisper's.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// A language code (`en`); `None`: detected from the first 30 s.
    pub language: Option<String>,
    /// Tried in order until a window's output passes the thresholds.
    pub temperatures: Vec<f32>,
    /// Above it, the output is too repetitive.
    pub compression_ratio_threshold: Option<f64>,
    /// Below it, the output is too unlikely.
    pub logprob_threshold: Option<f64>,
    /// Above it (and with an unlikely output), the window is silence.
    pub no_speech_threshold: Option<f64>,
    /// Seeds the samples drawn above temperature 0.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            language: None,
            temperatures: vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0],
            compression_ratio_threshold: Some(2.4),
            logprob_threshold: Some(-1.0),
            no_speech_threshold: Some(0.6),
            seed: 0,
        }
    }
}

/// One decoded window.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub start_s: f64,
    pub end_s: f64,
    pub decoded: Decoded,
    pub words: Vec<WordTiming>,
}

/// A recording's segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Transcription {
    pub language: String,
    pub duration_s: f64,
    pub segments: Vec<Segment>,
}

impl Transcription {
    /// Every word with its span (leading spaces trimmed), in time order.
    pub fn words(&self) -> Vec<text::Word> {
        let all = self.segments.iter().flat_map(|s| &s.words);
        all.map(|w| text::Word {
            start_s: w.start_s,
            end_s: w.end_s,
            label: w.word.trim().to_string(),
            line: 0,
        })
        .collect()
    }

    /// The words as the transcript the text features are aligned from.
    pub fn transcript(&self) -> text::Transcript {
        text::Transcript::new(text::Format::Json, Vec::new(), true, self.words())
    }

    pub fn text(&self) -> String {
        self.segments.iter().map(|s| s.decoded.text.as_str()).collect()
    }
}

/// A recogniser with the options it decodes with (what a service or a dataset build holds).
pub struct Asr {
    pub recogniser: Recogniser,
    pub options: Options,
}

impl Asr {
    /// [`Recogniser::transcribe`] with these options.
    pub fn transcribe(&self, samples: &[f32], progress: &mut dyn FnMut(f64)) -> Result<Transcription> {
        self.recogniser.transcribe(samples, &self.options, progress)
    }
}

/// A transcription under way: its features, options and language token, and where it has got to.
struct Reading<'a> {
    mel: &'a LogMel,
    options: &'a Options,
    language: u32,
    /// The first feature frame of the next window.
    seek: usize,
    /// The end of the last word so far.
    last_speech_s: f64,
    /// Windows decoded (each draws its own samples).
    window: u64,
}

/// A Whisper checkpoint ready to transcribe.
pub struct Recogniser {
    pub model: Whisper,
    pub tokenizer: Tokenizer,
    suppression: Suppression,
    alignment_heads: Vec<[usize; 2]>,
    pub path: PathBuf,
}

impl Recogniser {
    /// Loads a Hugging Face Whisper folder (or its `model.safetensors`).
    pub fn load(path: &Path) -> Result<Self> {
        let files = ModelFiles::locate(path)?;
        let config = WhisperConfig::read(&files.config)?;
        let generation =
            files.generation.as_deref().map(GenerationConfig::read).transpose()?.unwrap_or_default();
        let tokenizer = Tokenizer::read(&files.tokenizer, config.vocab_size)?;
        let layers = config.decoder_layers;
        let alignment_heads = match generation.alignment_heads {
            Some(heads) => heads,
            // openai-whisper's default: every head of the second half of the decoder.
            None => (layers / 2..layers)
                .flat_map(|l| (0..config.decoder_attention_heads).map(move |h| [l, h]))
                .collect(),
        };
        if let Some([l, h]) =
            alignment_heads.iter().find(|[l, h]| *l >= layers || *h >= config.decoder_attention_heads)
        {
            return Err(Error::model(
                files.generation.as_deref().unwrap_or(path),
                format!(
                    "alignment head [{l}, {h}] is not in a decoder of {layers} layers × {} heads",
                    config.decoder_attention_heads
                ),
            ));
        }
        let suppression = Suppression::new(
            &tokenizer,
            generation.suppress_tokens.as_deref(),
            generation.begin_suppress_tokens.as_deref(),
        );
        let model = Whisper::load(&files.weights, config)?;
        Ok(Self { model, tokenizer, suppression, alignment_heads, path: path.to_owned() })
    }

    fn decoder(&self) -> WindowDecoder<'_> {
        WindowDecoder { model: &self.model, tokenizer: &self.tokenizer, suppression: &self.suppression }
    }

    /// Transcribes 16 kHz mono `samples`; `progress` hears the seconds done after each window.
    pub fn transcribe(
        &self,
        samples: &[f32],
        options: &Options,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Transcription> {
        if samples.is_empty() {
            return Err(Error::Input { what: "audio of zero length: nothing to transcribe".into() });
        }
        let window = self.model.window_frames();
        let mel = LogMel::new(samples, self.model.config.num_mel_bins, window * HOP);
        let content_frames = mel.frames - window;
        let language = self.language(&mel, options)?;
        let code = self
            .tokenizer
            .specials
            .languages
            .iter()
            .find(|&&(_, id)| id == language)
            .map_or("en".to_string(), |(c, _)| c.clone());
        let mut out = Transcription {
            language: code,
            duration_s: samples.len() as f64 / SAMPLE_RATE_HZ as f64,
            segments: Vec::new(),
        };
        let mut read = Reading { mel: &mel, options, language, seek: 0, last_speech_s: 0.0, window: 0 };
        while read.seek < content_frames {
            let size = window.min(content_frames - read.seek);
            if let Some(segment) = self.read_window(&mut read, size, &out.language)? {
                out.segments.push(segment);
            }
            progress((read.seek as f64 / FRAMES_PER_S as f64).min(out.duration_s));
        }
        Ok(out)
    }

    /// Decodes the `size` frames from `read.seek` (a window, or what is left) in the language `code`:
    /// its segment, `None` when judged silent; moves `read` on.
    fn read_window(&self, read: &mut Reading, size: usize, code: &str) -> Result<Option<Segment>> {
        let (options, language) = (read.options, read.language);
        let offset_s = read.seek as f64 / FRAMES_PER_S as f64;
        let audio = self.model.encode(&read.mel.window(read.seek, size, self.model.window_frames()))?;
        let decoded = self.with_fallback(&audio, language, options, read.window)?;
        read.window += 1;
        let silent = options.no_speech_threshold.is_some_and(|t| decoded.no_speech_prob > t)
            && !options.logprob_threshold.is_some_and(|t| decoded.avg_logprob > t);
        if silent {
            read.seek += size;
            return Ok(None);
        }
        let span = (offset_s, offset_s + size as f64 / FRAMES_PER_S as f64);
        let alignment = self.align(&audio, language, &decoded.tokens, size, code)?;
        let (words, (start_s, end_s)) = segment_words(alignment, offset_s, span, read.last_speech_s);
        let end = words.last().map_or(end_s, |w| w.end_s);
        // openai-whisper's seek, but always forward: a last word ending within half a frame of the
        // window's start would otherwise read the same window again, forever.
        read.seek = if end > offset_s {
            ((end * FRAMES_PER_S as f64).round_ties_even() as usize).max(read.seek + 1)
        } else {
            read.seek + size
        };
        if let Some(w) = words.last() {
            read.last_speech_s = w.end_s;
        }
        // openai-whisper keeps an instantaneous or empty segment, emptied.
        Ok(Some(if start_s == end_s || decoded.text.trim().is_empty() {
            let decoded = Decoded { tokens: Vec::new(), text: String::new(), ..decoded };
            Segment { start_s, end_s, words: Vec::new(), decoded }
        } else {
            Segment { start_s, end_s, words, decoded }
        }))
    }

    fn language(&self, mel: &LogMel, options: &Options) -> Result<u32> {
        match &options.language {
            Some(code) => self.tokenizer.language(code).ok_or_else(|| Error::InvalidSetting {
                name: "language",
                value: code.clone(),
                expected: format!(
                    "a language of this model ({})",
                    self.tokenizer
                        .specials
                        .languages
                        .iter()
                        .map(|(c, _)| c.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }),
            None => {
                let window = self.model.window_frames();
                self.decoder().detect_language(&self.model.encode(&mel.window(0, window, window))?)
            }
        }
    }

    fn with_fallback(
        &self,
        audio: &audio::layers::Mat,
        language: u32,
        options: &Options,
        window: u64,
    ) -> Result<Decoded> {
        let mut rng = SplitMix64::new(options.seed ^ window.wrapping_mul(STREAM));
        let mut result = None;
        for &t in &options.temperatures {
            let d = self.decoder().decode(audio, language, t, &mut rng)?;
            let repetitive = options.compression_ratio_threshold.is_some_and(|c| d.compression_ratio > c);
            let unlikely = options.logprob_threshold.is_some_and(|l| d.avg_logprob < l);
            let silence = options.no_speech_threshold.is_some_and(|n| d.no_speech_prob > n) && unlikely;
            let done = silence || !(repetitive || unlikely);
            result = Some(d);
            if done {
                break;
            }
        }
        result.ok_or_else(|| Error::InvalidSetting {
            name: "temperature",
            value: "none".into(),
            expected: "at least one temperature".into(),
        })
    }

    /// The words of one window's text tokens: a forward pass over the whole sequence with the alignment
    /// heads' cross-attention kept (openai-whisper's `find_alignment`). `frames`: the window's feature
    /// frames with audio.
    fn align(
        &self,
        audio: &audio::layers::Mat,
        language: u32,
        text: &[u32],
        frames: usize,
        code: &str,
    ) -> Result<Vec<WordTiming>> {
        if text.is_empty() {
            return Ok(Vec::new());
        }
        let s = &self.tokenizer.specials;
        let prompt = self.decoder().prompt(language);
        let mut sequence = prompt.clone();
        sequence.extend_from_slice(text);
        sequence.push(s.eot);
        let (logits, qk) =
            self.model.decode(&mut self.model.start(audio), &sequence, &self.alignment_heads)?;
        let sot_len = prompt.len() - 1;
        let probs: Vec<f64> = text
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut row = logits.row(sot_len + i)[..s.eot as usize].to_vec();
                softmax(&mut row);
                row[t as usize] as f64
            })
            .collect();
        let full = alignment_matrix(&qk, frames / 2);
        let rows = text.len() + 1;
        let matrix = audio::layers::Mat {
            rows,
            cols: full.cols,
            data: full.data[sot_len * full.cols..(sot_len + rows) * full.cols].to_vec(),
        };
        Ok(find_alignment(&self.tokenizer, &matrix, text, &probs, code))
    }
}
