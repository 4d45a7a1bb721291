//! Shared by the service tests, the viewer test and the benchmark: a small seeded checkpoint that hears
//! through the acoustic encoder, synthetic speech, and the server started in-process.
#![allow(dead_code)] // each test binary uses its own part

use generate::Generator;
use model::{Checkpoint, ModelConfig, Tensor, TensorMap, Variant};
use serve::queue::Queue;
use serve::{Limits, Service};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A DSG checkpoint folder with small dimensions (latent 32, one layer) and seeded random weights,
/// listening through the 57-d acoustic features, with the ZeroEGGS statistics of the fixtures.
/// `None` (the test skips) without fixtures.
pub fn checkpoint(dir: &Path) -> Option<PathBuf> {
    let mut config = acoustic_config();
    let n = &mut config.network;
    (n.latent, n.layers, n.heads, n.ff, n.local_heads, n.style_latent, n.audio_latent) =
        (32, 1, 2, 64, 2, 8, 8);
    write_checkpoint(dir, config)
}

/// The published DSG network (latent 256, 8 layers) with seeded random weights, listening through the
/// acoustic features: the cost of the real model, for the benchmark.
pub fn published_size_checkpoint(dir: &Path) -> Option<PathBuf> {
    write_checkpoint(dir, acoustic_config())
}

fn acoustic_config() -> ModelConfig {
    let mut config = ModelConfig::published(Variant::Dsg);
    config.audio.encoder = "acoustic".into();
    config.audio.dim = audio::acoustic::ACOUSTIC_DIM;
    config
}

fn write_checkpoint(dir: &Path, config: ModelConfig) -> Option<PathBuf> {
    let mean = fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz")?;
    let mut noise = diffusion::GaussianNoise::new(11);
    let tensors: TensorMap = model::checkpoint::keys::expected(&config)
        .into_iter()
        .map(|(key, shape)| {
            let mut data = vec![0f32; shape.iter().product()];
            noise.fill(&mut data);
            let norm = key.contains("norm");
            data.iter_mut().for_each(|v| *v = if norm { 1.0 + 0.05 * *v } else { 0.05 * *v });
            (key, Tensor::new(shape, data))
        })
        .collect();
    let folder = dir.join("ckpt");
    Checkpoint { config, tensors, source: folder.clone(), stats: None }.save_folder(&folder).unwrap();
    let stats = motion::stats::Stats::load(&mean).unwrap();
    stats.write_safetensors(&folder.join(model::checkpoint::STATS_FILE)).unwrap();
    Some(folder)
}

/// `seconds` of a voiced, syllable-like 16 kHz signal.
pub fn speech_samples(seconds: f64) -> Vec<f32> {
    let n = (seconds * 16000.0) as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / 16000.0;
            let envelope = (t * std::f64::consts::PI * 3.0).sin().abs();
            (envelope
                * 0.3
                * ((t * 2.0 * std::f64::consts::PI * 140.0).sin()
                    + 0.4 * (t * 2.0 * std::f64::consts::PI * 420.0).sin())) as f32
        })
        .collect()
}

/// A 16 kHz mono PCM16 WAV file of `samples`.
pub fn wav(samples: &[f32]) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    let mut writer = hound::WavWriter::new(&mut bytes, spec).unwrap();
    for &s in samples {
        writer.write_sample((s * 32767.0) as i16).unwrap();
    }
    writer.finalize().unwrap();
    bytes.into_inner()
}

/// The service over `checkpoint` with a queue of `capacity` places and one worker, on 127.0.0.1 with
/// a free port, on the current tokio runtime.
pub async fn start_service(checkpoint: &Path, capacity: usize, limits: Limits) -> SocketAddr {
    let generator = Generator::load(checkpoint, None, None).unwrap();
    let service = Service {
        generator: Arc::new(generator),
        vectors: None,
        asr: None,
        queue: Queue::new(capacity, 1, 1),
        limits,
    };
    start(service.app()).await
}

/// Starts `app` on 127.0.0.1 with a free port, on the current tokio runtime.
pub async fn start(app: serve::App) -> SocketAddr {
    let listener = serve::bind("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(serve::serve(listener, app));
    addr
}
