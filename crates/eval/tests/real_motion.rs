//! Metric sanity on real ZeroEGGS motion (fixtures/zeggs/067): the raw-space FGD of a take against itself
//! is ~0 and clearly larger against a time-shifted copy or a copy with one joint frozen; beat consistency
//! of the take with its own speech beats the score against other speech.

use eval::autoencoder::{channel_major, Autoencoder, TrainOptions};
use eval::beat::{beat_consistency, BeatParams, ZEGGS_UPPER_BODY};
use eval::extractor::{Embedding, Extractor, ExtractorConfig, ExtractorKind};
use eval::frechet::frechet_distance_of_samples;
use eval::positions::Positions;
use eval::take::{onset_times_s, read_speech, Take};
use eval::windows::{Normaliser, WindowSpec};

const BVH: &str = "zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh";
const SPEC: WindowSpec = WindowSpec { frames: 20, stride: 10 };

fn fgd(norm: &Normaliser, a: &Positions, b: &Positions) -> f64 {
    let (wa, wb) = (norm.windows(a, SPEC).unwrap(), norm.windows(b, SPEC).unwrap());
    let dims = SPEC.frames * a.joints * 3;
    frechet_distance_of_samples(&wa, wa.len() / dims, &wb, wb.len() / dims, dims).unwrap().distance
}

/// The take with every frame rolled by `shift` frames (circularly).
fn rolled(p: &Positions, shift: usize) -> Positions {
    let row = p.joints * 3;
    let mut xyz = p.xyz[shift * row..].to_vec();
    xyz.extend_from_slice(&p.xyz[..shift * row]);
    Positions::new(p.frames, p.joints, p.fps, xyz).unwrap()
}

/// The reference take's upper body and the same take with the right elbow frozen.
fn reference_and_frozen(path: &std::path::Path) -> (Positions, Positions) {
    let mut bvh = motion::Bvh::read(path, motion::ReadOptions::default()).unwrap();
    let reference = Take::from_bvh(&bvh).unwrap().select(&ZEGGS_UPPER_BODY).unwrap();

    // Freeze the right elbow: its rotation channels keep their frame-0 values.
    let elbow = bvh.skeleton.index_of("RightForeArm").unwrap();
    let start = bvh.skeleton.channel_starts()[elbow];
    let width = bvh.skeleton.channel_count();
    let n_channels = bvh.skeleton.joints[elbow].channels.len();
    for f in 1..bvh.frames() {
        for c in start..start + n_channels {
            bvh.values[f * width + c] = bvh.values[c];
        }
    }
    let frozen_take = Take::from_bvh(&bvh).unwrap().select(&ZEGGS_UPPER_BODY).unwrap();
    (reference, frozen_take)
}

fn latent_fgd(ex: &Extractor, a: &Positions, b: &Positions) -> f64 {
    let k = ex.latent();
    let (za, zb) = (ex.encode(a).unwrap(), ex.encode(b).unwrap());
    frechet_distance_of_samples(&za, za.len() / k, &zb, zb.len() / k, k).unwrap().distance
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fgd_detects_time_shift_and_frozen_joint() {
    let Some(path) = fileio::fixture(BVH) else { return };
    let (reference, frozen_take) = reference_and_frozen(&path);
    let norm = Normaliser::fit(&[&reference]).unwrap();
    let same = fgd(&norm, &reference, &reference);
    let shifted = fgd(&norm, &reference, &rolled(&reference, 5));
    let frozen = fgd(&norm, &reference, &frozen_take);
    println!("raw FGD: self {same:.3e}, shifted by 5 frames {shifted:.3}, right elbow frozen {frozen:.3}");
    assert!(same.abs() < 1e-6, "FGD(ref, ref) = {same}");
    assert!(shifted > 1.0, "FGD against a time-shifted copy = {shifted}");
    assert!(frozen > shifted, "FGD against a frozen elbow = {frozen} (shifted {shifted})");

    // The same in the latent space of an extractor fitted to the reference take.
    let names = ZEGGS_UPPER_BODY.iter().map(|s| s.to_string()).collect();
    let ex = Extractor::train(&[&reference], &[None], names, SPEC, 32).unwrap();
    let (l_same, l_frozen) =
        (latent_fgd(&ex, &reference, &reference), latent_fgd(&ex, &reference, &frozen_take));
    println!("latent FGD: self {l_same:.3e}, right elbow frozen {l_frozen:.3}");
    assert!(l_same.abs() < 1e-9 && l_frozen > 1.0, "latent FGD self {l_same}, frozen {l_frozen}");
}

/// The GENEA autoencoder trained on the first 30 s of the take: training lowers the reconstruction loss
/// clearly, and its latent FGD is ~0 against the take itself and clearly larger against the time-shifted
/// and the frozen-elbow copies.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn autoencoder_learns_real_motion_and_its_fgd_separates_copies() {
    let Some(path) = fileio::fixture(BVH) else { return };
    let (reference, frozen) = reference_and_frozen(&path);
    let (reference, frozen) = (reference.slice_frames(0, 900).unwrap(), frozen.slice_frames(0, 900).unwrap());
    let names: Vec<String> = ZEGGS_UPPER_BODY.iter().map(|s| s.to_string()).collect();
    let config = ExtractorConfig {
        kind: ExtractorKind::Autoencoder,
        window: WindowSpec::GENEA_30,
        latent: 32,
        training: TrainOptions { epochs: EPOCHS, batch: 16, lr: 5e-4, seed: 7, ..TrainOptions::default() },
        ..ExtractorConfig::default()
    };
    let ex = Extractor::train_with(&[&reference], &[None], names.clone(), &config, &mut |_, _| {}).unwrap();

    // Reconstruction loss of the untrained (same seed) and the trained network on the training windows.
    let width = names.len() * 3;
    let windows = channel_major(&ex.normaliser.windows(&reference, ex.window).unwrap(), 30, width);
    let untrained = Autoencoder::genea(width, 30, 32, 7).unwrap().reconstruction_loss(&windows);
    let Embedding::Autoencoder(ae) = &ex.embedding else { panic!("autoencoder expected") };
    let trained = ae.reconstruction_loss(&windows);
    println!("reconstruction MSE (z-units²): untrained {untrained:.4}, after {EPOCHS} epochs {trained:.4}");
    assert!(trained < 0.5 * untrained, "untrained {untrained}, trained {trained}");

    let same = latent_fgd(&ex, &reference, &reference);
    let shifted = latent_fgd(&ex, &reference, &rolled(&reference, 5));
    let frozen = latent_fgd(&ex, &reference, &frozen);
    println!("autoencoder latent FGD: self {same:.3e}, shifted by 5 frames {shifted:.4}, right elbow frozen {frozen:.4}");
    assert!(same.abs() < 1e-6, "FGD(ref, ref) = {same}");
    assert!(shifted > 0.1, "shifted {shifted}");
    assert!(frozen > shifted, "frozen {frozen}, shifted {shifted}");
}

/// Autoencoder epochs in the test (seconds in the dev profile).
const EPOCHS: usize = 60;

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn beat_consistency_prefers_the_takes_own_speech() {
    let (Some(bvh), Some(own), Some(other)) = (
        fileio::fixture(BVH),
        fileio::fixture("zeggs/067_Speech_2_x_1_0.wav"),
        fileio::fixture("speech/mfa_acoustic_corpus.wav"),
    ) else {
        return;
    };
    // 26 s: the other speech is 26.7 s long.
    let frames = 780;
    let samples = 26 * 16000;
    let upper =
        Take::read_bvh(&bvh).unwrap().select(&ZEGGS_UPPER_BODY).unwrap().slice_frames(0, frames).unwrap();
    let params = BeatParams::default();
    let own_onsets = onset_times_s(&read_speech(&own).unwrap(), 0..samples).unwrap();
    let other_onsets = onset_times_s(&read_speech(&other).unwrap(), 0..samples).unwrap();
    let bc_own = beat_consistency(&upper, 0..frames, &own_onsets, None, &params).unwrap().score;
    let bc_other = beat_consistency(&upper, 0..frames, &other_onsets, None, &params).unwrap().score;
    println!(
        "BC own speech {bc_own:.4} ({} onsets), other speech {bc_other:.4} ({} onsets)",
        own_onsets.len(),
        other_onsets.len()
    );
    assert!(bc_own > bc_other, "own {bc_own} vs other {bc_other}");
}
