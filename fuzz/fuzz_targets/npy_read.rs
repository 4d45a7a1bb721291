//! Fuzzes the `.npy` reader: any bytes give an array or an error, never a panic or an allocation the
//! file's own size does not back.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = ohgesture_fuzz::scratch("a.npy", data);
    if let Ok(a) = fileio::read_npy::<f32>(&path) {
        assert_eq!(a.shape.iter().product::<usize>(), a.data.len());
    }
    let _ = fileio::read_npy::<bool>(&path);
    let _ = fileio::read_npy::<i64>(&path);
});
