//! Fuzzes both safetensors readers: the checkpoint's (crate `model`) and WavLM's (crate `audio`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = ohgesture_fuzz::scratch("a.safetensors", data);
    if let Ok(map) = model::checkpoint::read_safetensors(&path) {
        for t in map.values() {
            assert_eq!(t.shape.iter().product::<usize>(), t.data.len());
        }
    }
    let _ = model::Checkpoint::load(&path, None);
    let _ = audio::wavlm::TensorMap::from_safetensors(&path, audio::wavlm::NAMING);
});
