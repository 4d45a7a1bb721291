//! Reading golden arrays that numpy stored in Fortran order (`fileio` reads C order only): npyz reads
//! the member in file order and the values are permuted to C order here.

use std::path::Path;

/// An f32 member of an `.npz` as f64 values in C order, whichever order it was saved in.
pub fn npz_f32_c_order(path: &Path, name: &str) -> (Vec<usize>, Vec<f64>) {
    let mut archive = npyz::npz::NpzArchive::open(path).unwrap();
    let npy = archive.by_name(name).unwrap().unwrap_or_else(|| panic!("{name} not in {}", path.display()));
    let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
    let fortran = npy.order() == npyz::Order::Fortran;
    let raw: Vec<f64> = npy.into_vec::<f32>().unwrap().into_iter().map(f64::from).collect();
    if !fortran {
        return (shape, raw);
    }
    let mut out = vec![0.0; raw.len()];
    for (c_index, dst) in out.iter_mut().enumerate() {
        // Multi-index from the C index (last axis fastest), then its Fortran offset (first axis fastest).
        let mut idx = vec![0; shape.len()];
        let mut r = c_index;
        for (axis, &d) in shape.iter().enumerate().rev() {
            idx[axis] = r % d;
            r /= d;
        }
        let (mut f_offset, mut stride) = (0, 1);
        for (axis, &d) in shape.iter().enumerate() {
            f_offset += idx[axis] * stride;
            stride *= d;
        }
        *dst = raw[f_offset];
    }
    (shape, out)
}
