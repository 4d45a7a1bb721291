//! Mel, MFCC and onsets against librosa 0.11 (golden MANIFEST-2 §3–4).

use audio::onset::{normalize_envelope, onset_detect, onset_strength};
use audio::spectral::{
    hann_periodic, mel_filterbank, mel_spectrogram, mfcc, power_to_db, stft_power, MelConfig,
};
use fileio::Npz;

fn f64s(npz: &mut Npz, name: &str) -> Vec<f64> {
    npz.array::<f64>(name).unwrap().data
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Asserts |got − want| ≤ atol + rtol·|want| everywhere; returns the worst excess ratio for the log.
fn assert_close(name: &str, got: &[f64], want: &[f64], rtol: f64, atol: f64) {
    assert_eq!(got.len(), want.len(), "{name}: length");
    let mut worst = 0.0f64;
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        let err = (g - w).abs();
        let tol = atol + rtol * w.abs();
        assert!(err <= tol, "{name}[{i}]: got {g}, want {w}, |err| {err:e} > tol {tol:e}");
        worst = worst.max(err / tol.max(f64::MIN_POSITIVE));
    }
    eprintln!("{name}: worst error at {:.3} of the tolerance", worst);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn mel_and_mfcc_match_librosa() {
    let Some(path) = fileio::fixture("golden/mel_mfa_acoustic_corpus.npz") else { return };
    let mut g = Npz::open(&path).unwrap();
    let y = g.array::<f32>("y").unwrap().data;
    let config = MelConfig::librosa_default(16000);

    assert_close("window", &hann_periodic(2048), &f64s(&mut g, "window"), 0.0, 1e-15);
    assert_close("mel_fb", &mel_filterbank(&config).dense(), &f64s(&mut g, "mel_fb"), 1e-6, 0.0);

    let power = stft_power(&y, 2048, 512);
    assert_eq!((power.rows, power.cols), (1025, 836));
    let golden = Npz::open(&path).unwrap().array::<f64>("stft_power").unwrap();
    let (shape, want) = (golden.shape, golden.data);
    assert_eq!(shape, vec![1025, 836]);
    assert_close("stft_power (f32 golden)", &power.data, &want, 1e-4, 1e-6 * max_abs(&want));

    let mel = mel_spectrogram(&y, &config);
    let want = f64s(&mut g, "mel_power");
    assert_close("mel_power (f32 golden)", &mel.data, &want, 1e-4, 1e-6 * max_abs(&want));
    assert_close("mel_power_f64", &mel.data, &f64s(&mut g, "mel_power_f64"), 1e-9, 0.0);

    let db = power_to_db(&mel, Some(80.0));
    assert_close("mel_db", &db.data, &f64s(&mut g, "mel_db"), 0.0, 1e-3);

    let cc = mfcc(&db, 13);
    assert_eq!((cc.rows, cc.cols), (13, 836));
    assert_close("mfcc (f32 golden)", &cc.data, &f64s(&mut g, "mfcc"), 0.0, 2e-3);
    assert_close("mfcc_f64", &cc.data, &f64s(&mut g, "mfcc_f64"), 1e-9, 1e-8);
}

fn check_onsets(file: &str) {
    let Some(path) = fileio::fixture(file) else { return };
    let mut g = Npz::open(&path).unwrap();
    let y = g.array::<f32>("y").unwrap().data;
    let sr = g.array::<i64>("sr").unwrap().scalar() as u32;

    let env = onset_strength(&y, sr);
    assert_close(&format!("{file} onset_env"), &env, &f64s(&mut g, "onset_env"), 0.0, 1e-4);
    assert_close(&format!("{file} onset_env_f64"), &env, &f64s(&mut g, "onset_env_f64"), 0.0, 1e-8);
    let norm = normalize_envelope(&env);
    assert_close(&format!("{file} onset_env_norm"), &norm, &f64s(&mut g, "onset_env_norm"), 0.0, 1e-5);

    let r = onset_detect(&y, sr);
    let frames: Vec<usize> =
        g.array::<i64>("onset_frames").unwrap().data.iter().map(|&f| f as usize).collect();
    assert_eq!(r.frames, frames, "{file}: onset frames");
    assert_eq!(r.times_s, f64s(&mut g, "onset_times"), "{file}: onset times");
    assert_eq!(r.envelope, env);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn onsets_match_librosa_zeggs_067() {
    check_onsets("golden/onsets_zeggs_067_30s.npz");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn onsets_match_librosa_mfa_corpus() {
    check_onsets("golden/onsets_mfa_acoustic_corpus.npz");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn onsets_match_librosa_dsg_tts_16k() {
    check_onsets("golden/onsets_dsg_tts_16k.npz");
}
