//! [`generate::Stream`]: speech that arrives in chunks gives exactly the motion of the whole speech,
//! and each window's speech is encoded once, from a bounded span of samples (the encoder's work per
//! window does not grow with the stream's length). Tiny seeded models; no fixtures needed.

use audio::wavlm::{WavLm, WavLmConfig};
use generate::{Generator, Settings};
use model::{Checkpoint, ModelConfig, Tensor, TensorMap, Variant};
use std::path::{Path, PathBuf};

/// A small DSG checkpoint (latent 32, one layer) with seeded random weights and unit statistics,
/// hearing through `encoder` features of `audio_dim` values.
fn checkpoint(dir: &Path, encoder: &str, audio_dim: usize) -> PathBuf {
    let mut config = ModelConfig::published(Variant::Dsg);
    (config.audio.encoder, config.audio.dim) = (encoder.into(), audio_dim);
    let n = &mut config.network;
    (n.latent, n.layers, n.heads, n.ff, n.local_heads, n.style_latent, n.audio_latent) =
        (32, 1, 2, 64, 2, 8, 8);
    let mut noise = diffusion::GaussianNoise::new(3);
    let tensors: TensorMap = model::checkpoint::keys::expected(&config)
        .into_iter()
        .map(|(key, shape)| {
            let mut data = vec![0f32; shape.iter().product()];
            noise.fill(&mut data);
            let scale = if key.contains("norm") { 1.0 } else { 0.0 };
            data.iter_mut().for_each(|v| *v = scale + 0.05 * *v);
            (key, Tensor::new(shape, data))
        })
        .collect();
    let folder = dir.join("ckpt");
    Checkpoint { config, tensors, source: folder.clone(), stats: None }.save_folder(&folder).unwrap();
    let dims = motion::features::layout::DIMS;
    let stats = motion::stats::Stats::new(vec![0.0; dims], vec![1.0; dims]).unwrap();
    stats.write_safetensors(&folder.join(model::checkpoint::STATS_FILE)).unwrap();
    folder
}

/// `seconds` of a voiced, syllable-like 16 kHz signal.
fn speech(seconds: f64) -> Vec<f32> {
    (0..(seconds * 16000.0) as usize)
        .map(|i| {
            let t = i as f64 / 16000.0;
            let envelope = (t * std::f64::consts::PI * 3.0).sin().abs();
            (envelope * 0.3 * (t * 2.0 * std::f64::consts::PI * 140.0).sin()) as f32
        })
        .collect()
}

fn settings() -> Settings {
    Settings { steps: 2, seed: 9, masked_first_seed: true, ..Settings::default() }
}

/// Streams `samples` in chunks of `chunk` samples: all frames, and the samples encoded for each window.
fn stream(generator: &Generator, samples: &[f32], chunk: usize) -> (Vec<f32>, Vec<u64>) {
    let mut stream = generator.stream(&settings()).unwrap();
    let (mut frames, mut per_window, mut before) = (vec![], vec![], 0);
    for part in samples.chunks(chunk) {
        for window in stream.push(part).unwrap() {
            frames.extend(window);
            per_window.push(stream.encoded_samples() - before);
            before = stream.encoded_samples();
        }
    }
    stream.finish().unwrap().into_iter().for_each(|w| frames.extend(w));
    (frames, per_window)
}

fn offline(generator: &Generator, samples: &[f32]) -> Vec<f32> {
    let speech = generator.encode_speech(samples).unwrap();
    generator.generate(&speech, None, &settings(), |_| {}).unwrap().normalised
}

#[test]
fn acoustic_streams_equal_the_whole_speech_with_bounded_work_per_window() {
    let dir = tempfile::tempdir().unwrap();
    let generator = Generator::load(&checkpoint(dir.path(), "acoustic", 57), None, None).unwrap();
    let samples = speech(30.3);
    let (streamed, per_window) = stream(&generator, &samples, 4801);
    assert_eq!(streamed, offline(&generator, &samples), "the same frames, bit for bit");
    assert_eq!(per_window.len(), 7, "the windows finished before the end: {per_window:?}");
    // 80 frames of 800 samples; each push also rereads the window (1 024) and hop (800) before its
    // first frame. The whole speech so far (the old way) would be 64 000 more each window.
    let pushes = (64_000u64).div_ceil(4801) + 1;
    let bound = 80 * 800 + pushes * (1024 + 800);
    assert!(per_window.iter().all(|&n| n <= bound), "{per_window:?} past {bound}");
    assert!(per_window[1..].iter().all(|&n| n >= 64_000), "every new sample once: {per_window:?}");
}

#[test]
fn wavlm_streams_encode_each_chunk_once_and_equal_the_whole_speech() {
    let config = WavLmConfig {
        hidden_size: 32,
        num_hidden_layers: 1,
        num_attention_heads: 2,
        intermediate_size: 64,
        conv_dim: vec![32; 7],
        ..WavLmConfig::large()
    };
    let wavlm = WavLm::random(config, 5).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = checkpoint(dir.path(), "wavlm-large", 32);
    let generator = Generator::load(&ckpt, None, None).unwrap().with_wavlm(wavlm);
    let samples = speech(13.1);
    let (streamed, per_window) = stream(&generator, &samples, 16000);
    let want = offline(&generator, &samples);
    assert_eq!(streamed.len(), want.len());
    let worst = streamed.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    // The same chunks through the same network; only the kernels' thread split could differ.
    assert!(worst <= 1e-6, "streamed and whole-speech motion differ by {worst}");
    let chunk = audio::wavlm::encode::WINDOW_SAMPLES as u64;
    assert_eq!(per_window, [chunk; 3], "one 4.4 s chunk per window, never the speech so far");
}
