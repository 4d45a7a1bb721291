//! A checkpoint trained on normalised speech features (its statistics hold `audio_mean`/`audio_std`)
//! hears raw features exactly as training showed them; one without them hears the features as they are.

use generate::{Generator, Settings, Speech};
use model::{Checkpoint, ModelConfig, Variant, Weights};
use motion::stats::Stats;
use std::path::Path;

const AUDIO_DIM: usize = 5;

/// A small random checkpoint folder with identity motion statistics and `audio` speech statistics.
fn write_checkpoint(dir: &Path, audio: Option<Stats>) {
    let mut config = ModelConfig::published(Variant::Dsg);
    (config.audio.encoder, config.audio.dim) = ("acoustic".into(), AUDIO_DIM);
    let n = &mut config.network;
    (n.latent, n.layers, n.heads, n.ff, n.local_heads, n.style_latent, n.audio_latent) =
        (32, 1, 2, 64, 2, 8, 8);
    let weights = Weights::init(config.clone(), 3);
    Checkpoint { config, tensors: weights.to_tensors(), source: dir.into(), stats: None }
        .save_folder(dir)
        .unwrap();
    let dims = motion::features::layout::DIMS;
    let mut stats = Stats::new(vec![0.0; dims], vec![1.0; dims]).unwrap();
    stats.audio = audio.map(Box::new);
    stats.write_safetensors(&dir.join(model::checkpoint::STATS_FILE)).unwrap();
}

fn checkpoint(dir: &Path, audio: Option<Stats>) -> Generator {
    write_checkpoint(dir, audio);
    Generator::load(dir, None, None).unwrap()
}

#[test]
fn speech_features_are_normalised_with_the_checkpoint_statistics() {
    let frames = 30;
    let raw: Vec<f32> = (0..frames * AUDIO_DIM).map(|i| -300.0 + 7.0 * (i % 13) as f32).collect();
    let (mean, std): (Vec<f64>, Vec<f64>) =
        (vec![-280.0, -270.0, -260.0, -250.0, -240.0], vec![20.0, 30.0, 0.001, 50.0, 60.0]);
    let normalised: Vec<f32> = raw
        .iter()
        .enumerate()
        .map(|(i, &x)| ((x as f64 - mean[i % AUDIO_DIM]) / std[i % AUDIO_DIM].max(0.01)) as f32)
        .collect();
    let settings = Settings { steps: 3, seed: 5, ..Settings::default() };
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    let trained_on_normalised = checkpoint(dirs[0].path(), Some(Stats::new(mean, std).unwrap()));
    let trained_on_raw = checkpoint(dirs[1].path(), None);
    let run = |g: &Generator, data: Vec<f32>| {
        let speech = Speech { frames, dim: AUDIO_DIM, data };
        g.generate(&speech, None, &settings, |_| {}).unwrap().normalised
    };
    let heard_normalised = run(&trained_on_normalised, raw.clone());
    let worst = heard_normalised
        .iter()
        .zip(run(&trained_on_raw, normalised))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "the statistics' normalisation differs from normalising first by {worst}");
    assert_ne!(heard_normalised, run(&trained_on_raw, raw), "without statistics the features stay raw");
}

#[test]
fn speech_statistics_of_another_width_are_an_error() {
    let dir = tempfile::tempdir().unwrap();
    write_checkpoint(dir.path(), Some(Stats::new(vec![0.0; 3], vec![1.0; 3]).unwrap()));
    let err = Generator::load(dir.path(), None, None).err().expect("an error").to_string();
    assert!(err.contains("speech statistics of 3 dimensions") && err.contains("has 5"), "{err}");
}
