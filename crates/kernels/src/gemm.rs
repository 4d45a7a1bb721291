//! The portable path of [`crate::product`]: a bias pass, the `gemm` crate, a GELU pass.

use crate::team::SendPtr;
use crate::{gelu_scalar, Mat, MatMut, Ops};

/// Rows of a row-major destination per `gemm` call. Above 8·NR = 48 (its AVX-512 f32 kernel's
/// `lhs packing threshold`) `gemm` repacks the weight operand on every call, which costs more than it saves
/// at our sizes; row blocks also give the threads their work.
const ROW_BLOCK: usize = 48;

/// [`crate::product`] on views that it has checked, row blocks on the thread team when `parallel`.
pub(crate) fn product(mut dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, ops: Ops<'_>, parallel: bool) {
    let mut accumulate = ops.accumulate;
    if let Some(bias) = ops.bias {
        if accumulate {
            dst.add_rows(bias)
        } else {
            dst.fill_rows(bias)
        }
        accumulate = true;
    }
    let (rows, cols, rs, cs) = (dst.rows, dst.cols, dst.rs, dst.cs);
    // Row blocks of a destination whose rows overlap (or a column-major one) would not be disjoint.
    let blocks = if cs == 1 && rs >= cols { rows.div_ceil(ROW_BLOCK) } else { 1 };
    let per_block = rows.div_ceil(blocks);
    let c = SendPtr(dst.data.as_mut_ptr());
    let block = |i: usize| {
        let first = i * per_block;
        let rows = per_block.min(rows - first);
        let a = Mat { data: &a.data[first * a.rs..], rows, ..a };
        // SAFETY: `product_on` checked every index of the three views; blocks are disjoint row ranges of
        // `dst` (or the whole of it), which stays mutably borrowed for this call.
        unsafe {
            let c = c.get().add(first * rs);
            gemm_call(c, rows, cols, rs, cs, a, b, accumulate);
            if ops.gelu {
                for r in 0..rows {
                    for j in 0..cols {
                        let v = c.add(r * rs + j * cs);
                        *v = gelu_scalar(*v);
                    }
                }
            }
        }
    };
    if parallel && blocks > 1 {
        crate::team::for_each(blocks, block);
    } else {
        (0..blocks).for_each(block);
    }
}

/// One single-threaded `gemm` call into the `rows × cols` destination at `c`.
///
/// # Safety
/// `c` with strides `rs`, `cs` and the views `a`, `b` cover the product, and nothing else writes there.
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_call(
    c: *mut f32,
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
    a: Mat<'_>,
    b: Mat<'_>,
    accumulate: bool,
) {
    gemm::gemm(
        rows,
        cols,
        a.cols,
        c,
        cs as isize,
        rs as isize,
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
        gemm::Parallelism::None,
    );
}
