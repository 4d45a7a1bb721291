//! Fuzzes audio decoding (WAV by its header, anything else through symphonia's probe: FLAC, MP3, OGG…)
//! and what follows it for a speech file: mixing to mono and resampling to 16 kHz.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    ohgesture_fuzz::let_caught_panics_unwind();
    let path = ohgesture_fuzz::scratch("speech", data);
    let Ok(decoded) = audio::decode(&path, 30.0) else { return };
    let mono = decoded.to_mono();
    let duration_s = mono.len() as f64 / f64::from(decoded.sample_rate_hz);
    assert!(duration_s <= 30.0 + 1e-6, "{duration_s} s passed a 30 s limit");
    let _ = audio::resample(&mono, decoded.sample_rate_hz, 16_000);
});
