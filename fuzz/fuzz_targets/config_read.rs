//! Fuzzes the configuration readers: a training `config.toml`, a checkpoint folder's model
//! `config.toml`, a WavLM `config.json`, and a Whisper folder's `config.json`,
//! `generation_config.json` and `tokenizer.json`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let toml = ohgesture_fuzz::scratch("config.toml", data);
    let _ = train::TrainConfig::read(&toml);
    let _ = model::ModelConfig::read(&toml);
    let json = ohgesture_fuzz::scratch("config.json", data);
    if let Ok(c) = audio::wavlm::WavLmConfig::from_json_file(&json) {
        let _ = (c.hop_samples(), c.receptive_field(), c.n_frames(16_000));
    }
    let _ = asr::WhisperConfig::read(&json);
    let _ = asr::GenerationConfig::read(&json);
    if let Ok(t) = asr::Tokenizer::read(&json, 4096) {
        let _ = (t.text(&[0, 1, 2, 4095]), t.language("en"));
    }
});
