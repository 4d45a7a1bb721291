//! The tiny Whisper of `tests/data/tiny` (made by `tools/make_tiny.py`) against what transformers and
//! openai-whisper give for it: features, encoder, logits, greedy tokens, DTW, and a whole transcription
//! with word timings.

use asr::mel::LogMel;
use asr::model::Whisper;
use asr::{Options, Recogniser, WhisperConfig};
use safetensors::SafeTensors;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny")
}

fn expected_json() -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir().join("expected.json")).unwrap()).unwrap()
}

/// An f32 tensor of `expected.safetensors`: shape and values.
fn expected(name: &str) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(dir().join("expected.safetensors")).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let t = st.tensor(name).unwrap();
    let data = t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    (t.shape().to_vec(), data)
}

fn clip() -> Vec<f32> {
    audio::load(&dir().join("clip.wav"), &audio::LoadOptions::default()).unwrap().samples
}

/// transformers' encoder input: the stored 320 frames, then the silence frame to 3000.
fn reference_features() -> LogMel {
    let ((_, head), (_, tail)) = (expected("features"), expected("features_tail"));
    let mut data = vec![0f32; 80 * 3000];
    for m in 0..80 {
        data[m * 3000..m * 3000 + 320].copy_from_slice(&head[m * 320..(m + 1) * 320]);
        data[m * 3000 + 320..(m + 1) * 3000].fill(tail[m]);
    }
    LogMel { n_mels: 80, frames: 3000, data }
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn model() -> Whisper {
    let config = WhisperConfig::read(&dir().join("config.json")).unwrap();
    Whisper::load(&dir().join("model.safetensors"), config).unwrap()
}

#[test]
fn features_equal_the_feature_extractor() {
    let ours = LogMel::new(&clip(), 80, 480_000).window(0, 3000, 3000);
    let diff = max_abs_diff(&ours.data, &reference_features().data);
    assert!(diff < 1e-4, "log-mel differs by {diff}");
}

#[test]
fn encoder_and_decoder_equal_transformers() {
    let model = model();
    let audio = model.encode(&reference_features()).unwrap();
    let (shape, want) = expected("encoder");
    assert_eq!(shape, vec![audio.rows, audio.cols]);
    let diff = max_abs_diff(&audio.data, &want);
    assert!(diff < 1e-4, "encoder output differs by {diff}");

    let tokens: Vec<u32> = serde_json::from_value(expected_json()["logits_tokens"].clone()).unwrap();
    let (logits, _) = model.decode(&mut model.start(&audio), &tokens, &[]).unwrap();
    let (shape, want) = expected("logits");
    assert_eq!(shape, vec![logits.rows, logits.cols]);
    let diff = max_abs_diff(&logits.data, &want);
    assert!(diff < 1e-4, "logits differ by {diff}");

    // One token at a time through the cache gives the same logits as the whole sequence.
    let mut state = model.start(&audio);
    let mut last = Vec::new();
    for &t in &tokens {
        last = model.decode(&mut state, &[t], &[]).unwrap().0.data;
    }
    let diff = max_abs_diff(&last, &logits.data[(tokens.len() - 1) * logits.cols..]);
    assert!(diff < 1e-4, "cached decoding differs by {diff}");
}

#[test]
fn dtw_takes_openai_whispers_path() {
    let (shape, cost) = expected("dtw_cost");
    let cost: Vec<f64> = cost.iter().map(|&v| v as f64).collect();
    let (rows, cols) = asr::timing::dtw(&cost, shape[0], shape[1]);
    let path: Vec<[isize; 2]> = serde_json::from_value(expected_json()["dtw_path"].clone()).unwrap();
    let ours: Vec<[isize; 2]> = rows.into_iter().zip(cols).map(|(r, c)| [r, c]).collect();
    assert_eq!(ours, path);
}

#[test]
fn transcription_equals_openai_whisper() {
    let recogniser = Recogniser::load(&dir()).unwrap();
    let got = recogniser.transcribe(&clip(), &Options::default(), &mut |_| {}).unwrap();
    let want = &expected_json()["transcribe"];
    assert_eq!(got.language, expected_json()["language"].as_str().unwrap());
    let segments = want["segments"].as_array().unwrap();
    assert_eq!(got.segments.len(), segments.len());
    let greedy: Vec<u32> = serde_json::from_value(expected_json()["greedy_tokens"].clone()).unwrap();
    assert_eq!(got.segments[0].decoded.tokens, greedy);
    for (ours, theirs) in got.segments.iter().zip(segments) {
        let close = |a: f64, b: &Value, tol: f64| (a - b.as_f64().unwrap()).abs() <= tol;
        assert_eq!(ours.decoded.text, theirs["text"].as_str().unwrap());
        assert!(
            close(ours.start_s, &theirs["start"], 1e-9) && close(ours.end_s, &theirs["end"], 1e-9),
            "{ours:?} {theirs}"
        );
        assert!(close(ours.decoded.avg_logprob, &theirs["avg_logprob"], 1e-4), "{ours:?} {theirs}");
        assert!(close(ours.decoded.no_speech_prob, &theirs["no_speech_prob"], 1e-4));
        let words = theirs["words"].as_array().unwrap();
        assert_eq!(ours.words.len(), words.len(), "{ours:?} {theirs}");
        for (w, t) in ours.words.iter().zip(words) {
            assert_eq!(w.word, t["word"].as_str().unwrap());
            assert!(close(w.start_s, &t["start"], 1e-9) && close(w.end_s, &t["end"], 1e-9), "{w:?} {t}");
            assert!(close(w.probability, &t["probability"], 1e-4), "{w:?} {t}");
        }
    }
    assert_eq!(got.text(), want["text"].as_str().unwrap());
}

#[test]
fn long_speech_is_read_window_after_window() {
    // The clip, 30 s of silence, the clip again: 36 s, more than one window.
    let clip = clip();
    let mut long = clip.clone();
    long.extend(std::iter::repeat_n(0.0, 30 * 16_000));
    long.extend_from_slice(&clip);
    let recogniser = Recogniser::load(&dir()).unwrap();
    let mut progress = Vec::new();
    let got = recogniser.transcribe(&long, &Options::default(), &mut |s| progress.push(s)).unwrap();
    let duration_s = long.len() as f64 / 16_000.0;
    assert!(progress.windows(2).all(|w| w[0] < w[1]), "the seek only moves on: {progress:?}");
    assert!(got.segments.windows(2).all(|w| w[0].start_s <= w[1].start_s));
    let words = got.words();
    assert!(words.windows(2).all(|w| w[0].end_s <= w[1].start_s + 1e-9), "{words:?}");
    assert!(words.iter().all(|w| 0.0 <= w.start_s && w.start_s <= w.end_s && w.end_s <= duration_s + 1e-9));
    // The tiny model says its two words to any sound: each window starts at the last word's end.
    assert!(got.segments.len() >= 2, "{:?}", got.segments);
    for pair in got.segments.windows(2).filter(|p| !p[0].words.is_empty()) {
        assert_eq!(pair[1].start_s, pair[0].words.last().unwrap().end_s, "{pair:?}");
    }
    assert!(
        (progress.last().unwrap() - duration_s).abs() < 0.01,
        "the whole recording is read: {progress:?}"
    );
}
