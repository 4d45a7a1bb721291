//! Fuzzes the `.pt` reader (torch.save's zip: the pickle, the storages, the views into them) and the
//! checkpoint loader behind it.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = ohgesture_fuzz::scratch("a.pt", data);
    if let Ok(pt) = model::checkpoint::read_pt_file(&path) {
        for t in pt.tensors.values() {
            assert_eq!(t.shape.iter().product::<usize>(), t.data.len());
        }
    }
    let _ = model::Checkpoint::load(&path, None);
});
