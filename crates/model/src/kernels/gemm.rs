//! [`super::matmul`] through the `gemm` crate, for CPUs without AVX-512F.

use super::{check_views, Mat, MatMut, PARALLEL_WORK};

/// Rows of a row-major destination per `gemm` call. Above 8·NR = 48 (its AVX-512 f32 kernel's
/// `lhs packing threshold`) `gemm` repacks the weight operand on every call, which costs more than it saves
/// at our sizes; row blocks also give the threads their work.
const ROW_BLOCK: usize = 48;

/// [`super::matmul`] through the `gemm` crate.
pub(super) fn gemm_blocks(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool) {
    check_views(&dst, &a, b.cols);
    if dst.rows == 0 || dst.cols == 0 {
        return;
    }
    let work = dst.rows * dst.cols * a.cols;
    if dst.cs != 1 || dst.rs < dst.cols {
        let threads =
            if work >= PARALLEL_WORK { gemm::Parallelism::Rayon(0) } else { gemm::Parallelism::None };
        return gemm_call(dst, a, b, accumulate, threads);
    }
    let blocks = dst.rows.div_ceil(ROW_BLOCK);
    let per_block = dst.rows.div_ceil(blocks);
    let (cols, rs) = (dst.cols, dst.rs);
    let mut parts = Vec::with_capacity(blocks);
    let (mut rest, mut first) = (dst.data, 0);
    while first < dst.rows {
        let rows = per_block.min(dst.rows - first);
        let (head, tail) = rest.split_at_mut((rows * rs).min(rest.len()));
        parts.push((first, MatMut { data: head, rows, cols, rs, cs: 1 }));
        (rest, first) = (tail, first + rows);
    }
    let run = |(first, part): (usize, MatMut<'_>)| {
        let a_part = Mat { data: &a.data[first * a.rs..], rows: part.rows, ..a };
        gemm_call(part, a_part, b, accumulate, gemm::Parallelism::None)
    };
    if work >= PARALLEL_WORK && parts.len() > 1 {
        use rayon::prelude::*;
        parts.into_par_iter().for_each(run);
    } else {
        parts.into_iter().for_each(run);
    }
}

/// One `gemm` call on views that `matmul` has bounds-checked.
fn gemm_call(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool, threads: gemm::Parallelism) {
    // SAFETY: `matmul` checked that every index of the three views is inside its slice; `dst` is a
    // unique borrow, so it does not alias the inputs.
    unsafe {
        gemm::gemm(
            dst.rows,
            dst.cols,
            a.cols,
            dst.data.as_mut_ptr(),
            dst.cs as isize,
            dst.rs as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            threads,
        );
    }
}
