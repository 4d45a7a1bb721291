//! Decoding every speech fixture, every PCM flavour, and refusing bad files.

use audio::{decode, load, Error, LoadOptions};
use std::path::Path;

/// (fixture, channels, native rate, native frames) — frame counts from Python's `wave` module and the
/// FLAC STREAMINFO block.
const FIXTURES: [(&str, usize, u32, usize); 8] = [
    ("speech/dsg_tts_24k.wav", 1, 24000, 222_336),
    ("speech/mfa_acoustic_corpus.wav", 1, 16000, 427_572),
    ("speech/mfa_dummy_1s.wav", 1, 16000, 16_000),
    ("speech/mfa_michaelandsickmichael_stereo.wav", 2, 16000, 839_053),
    ("speech/praatio_bobby_48k.wav", 1, 48000, 57_342),
    ("speech/praatio_mary.wav", 1, 48000, 89_745),
    ("speech/mfa_michael.flac", 1, 16000, 21_739),
    ("zeggs/067_Speech_2_x_1_0.wav", 1, 16000, 1_101_333),
];

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn every_fixture_decodes_to_its_duration_at_16k() {
    for (name, channels, rate, frames) in FIXTURES {
        let Some(path) = fileio::fixture(name) else { return };
        let native = decode(&path, 7200.0).unwrap();
        assert_eq!((native.channels, native.sample_rate_hz), (channels, rate), "{name}");
        assert_eq!(native.interleaved.len(), frames * channels, "{name}");
        let w = load(&path, &LoadOptions::default()).unwrap();
        assert_eq!(w.sample_rate_hz, 16000);
        let expected = (frames as u64 * 16000).div_ceil(rate as u64) as usize;
        assert_eq!(w.samples.len(), expected, "{name}");
        assert!((w.duration_s() - frames as f64 / rate as f64).abs() < 1e-3, "{name}");
        assert!(w.samples.iter().all(|s| s.is_finite() && s.abs() <= 1.5), "{name}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn pcm16_is_int16_over_32768_like_librosa() {
    let Some(path) = fileio::fixture("golden/onsets_mfa_acoustic_corpus.npz") else { return };
    let want = fileio::Npz::open(&path).unwrap().array::<f32>("y").unwrap().data;
    let got =
        load(&fileio::fixture("speech/mfa_acoustic_corpus.wav").unwrap(), &LoadOptions::default()).unwrap();
    assert_eq!(got.samples, want);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn stereo_is_the_channel_mean() {
    let Some(path) = fileio::fixture("speech/mfa_michaelandsickmichael_stereo.wav") else { return };
    let native = decode(&path, 7200.0).unwrap();
    let mono = native.to_mono();
    for (i, m) in mono.iter().enumerate().step_by(9973) {
        let (l, r) = (native.interleaved[2 * i], native.interleaved[2 * i + 1]);
        assert_eq!(*m, ((l as f64 + r as f64) / 2.0) as f32);
    }
}

fn write_wav(path: &Path, spec: hound::WavSpec, values: &[f64]) {
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for &v in values {
        match (spec.sample_format, spec.bits_per_sample) {
            (hound::SampleFormat::Float, _) => w.write_sample(v as f32).unwrap(),
            (_, 8) => w.write_sample((v * 128.0) as i8).unwrap(),
            (_, 16) => w.write_sample((v * 32768.0) as i16).unwrap(),
            (_, bits) => w.write_sample((v * (1u64 << (bits - 1)) as f64) as i32).unwrap(),
        }
    }
    w.finalize().unwrap();
}

#[test]
fn every_pcm_width_and_float_decode_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let values = [0.0, 0.5, -0.5, 0.25, -1.0, 0.125];
    for (bits, format) in [
        (8, hound::SampleFormat::Int),
        (16, hound::SampleFormat::Int),
        (24, hound::SampleFormat::Int),
        (32, hound::SampleFormat::Int),
        (32, hound::SampleFormat::Float),
    ] {
        let path = dir.path().join(format!("t{bits}{format:?}.wav"));
        let spec =
            hound::WavSpec { channels: 2, sample_rate: 22050, bits_per_sample: bits, sample_format: format };
        write_wav(&path, spec, &values);
        let d = decode(&path, 10.0).unwrap();
        assert_eq!((d.channels, d.sample_rate_hz), (2, 22050));
        let got: Vec<f64> = d.interleaved.iter().map(|&v| v as f64).collect();
        assert_eq!(got, values, "{bits}-bit {format:?}");
        assert_eq!(d.to_mono(), vec![0.25, -0.125, -0.4375]);
    }
}

#[test]
fn bad_files_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.wav");
    std::fs::write(&empty, b"").unwrap();
    let err = decode(&empty, 10.0).unwrap_err();
    assert!(matches!(err, Error::Unsupported { .. } | Error::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("empty.wav"));

    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "this is not audio at all, just text").unwrap();
    assert!(matches!(decode(&text, 10.0), Err(Error::Unsupported { .. })));

    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let silent = dir.path().join("nosamples.wav");
    write_wav(&silent, spec, &[]);
    assert!(matches!(decode(&silent, 10.0), Err(Error::Empty { .. })));

    let long = dir.path().join("long.wav");
    write_wav(&long, spec, &vec![0.1; 32000]);
    let err = decode(&long, 1.5).unwrap_err();
    assert!(matches!(err, Error::TooLong { .. }) && err.to_string().contains("2.0 s"), "{err}");

    let bytes = std::fs::read(&long).unwrap();
    let truncated = dir.path().join("truncated.wav");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let err = decode(&truncated, 10.0).unwrap_err();
    assert!(matches!(err, Error::Corrupt { .. }) && err.to_string().contains("truncated.wav"), "{err}");

    // A data chunk claiming 4 GB in a file of a few bytes (a stream that never set the length).
    let mut claims = bytes[..44 + 64].to_vec();
    claims[40..44].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let huge = dir.path().join("claims.wav");
    std::fs::write(&huge, &claims).unwrap();
    let err = decode(&huge, 1e9).unwrap_err();
    assert!(matches!(err, Error::Corrupt { .. }) && err.to_string().contains("holds at most 54"), "{err}");

    // Found by fuzzing: a header's 704 MHz rate made resampling to 16 kHz run for minutes.
    let mut fast = bytes[..44 + 64].to_vec();
    fast[24..28].copy_from_slice(&704_756_608u32.to_le_bytes());
    fast[28..32].copy_from_slice(&(704_756_608u32 * 2).to_le_bytes());
    fast[40..44].copy_from_slice(&64u32.to_le_bytes());
    let fast_path = dir.path().join("fast.wav");
    std::fs::write(&fast_path, &fast).unwrap();
    let err = decode(&fast_path, 10.0).unwrap_err();
    assert!(matches!(err, Error::Corrupt { .. }) && err.to_string().contains("704756608 Hz"), "{err}");

    let missing = dir.path().join("missing.flac");
    assert!(matches!(decode(&missing, 10.0), Err(Error::Io { .. })));
}

/// Found by fuzzing: a file that is not WAV by its first bytes goes to symphonia, whose probe scans
/// ahead for a container's marker; a RIFF/WAVE header found further on with 65,535 channels of 16
/// bits overflowed a u16 in its WAVE reader (a panic under overflow checks). A panic inside
/// symphonia is now an error naming the file.
#[test]
fn a_header_that_breaks_the_fallback_decoder_is_an_error() {
    let mut bytes = b"this is no audio header".repeat(20);
    bytes.extend_from_slice(b"RIFF\x24\xc0\x01\x00WAVEfmt \x10\x00\x00\x00");
    let (pcm, channels, bits) = (1u16, u16::MAX, 16u16);
    for field in [pcm.to_le_bytes(), channels.to_le_bytes()] {
        bytes.extend_from_slice(&field);
    }
    for field in [48_000u32.to_le_bytes(), 96_000u32.to_le_bytes()] {
        bytes.extend_from_slice(&field);
    }
    for field in [2u16.to_le_bytes(), bits.to_le_bytes()] {
        bytes.extend_from_slice(&field);
    }
    bytes.extend_from_slice(b"data\x00\xc0\x01\x00");
    bytes.extend((0..4096u32).map(|i| (i * 7919 % 251) as u8));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stray.wav");
    std::fs::write(&path, &bytes).unwrap();
    let err = decode(&path, 10.0).unwrap_err();
    assert!(matches!(err, Error::Corrupt { .. }) && err.to_string().contains("stray.wav"), "{err}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn loudness_normalisation_reaches_the_target() {
    let Some(path) = fileio::fixture("speech/mfa_acoustic_corpus.wav") else { return };
    let w = load(&path, &LoadOptions::default().with_loudness()).unwrap();
    let lufs = audio::loudness::integrated_loudness_lufs(&w.samples, 16000).unwrap();
    assert!((lufs + 23.0).abs() < 0.1, "{lufs} LUFS");
}
