//! Fuzzes the safe unpickler on its own (the `data.pkl` of a `.pt` file): no panic, no hang, no
//! allocation beyond its stated bounds, and no callable outside the allow-list.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = model::checkpoint::pickle::unpickle(data);
});
