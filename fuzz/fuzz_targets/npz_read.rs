//! Fuzzes the `.npz` reader (a zip of `.npy` members, stored or deflated).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = ohgesture_fuzz::scratch("a.npz", data);
    let Ok(mut npz) = fileio::Npz::open(&path) else { return };
    for name in npz.names() {
        if let Ok(a) = npz.array::<f64>(&name) {
            assert_eq!(a.shape.iter().product::<usize>(), a.data.len());
        }
    }
    let _ = npz.array::<f32>("absent");
});
