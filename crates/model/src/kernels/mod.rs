//! CPU kernels of the forward pass: matrix multiply, LayerNorm, GELU, SiLU, softmax.
//!
//! All matrices are f32 views with explicit row and column strides (in elements). Products run in
//! [`avx512`]'s tiles on CPUs that have AVX-512F, else through the `gemm` crate ([`gemm`]).

#[cfg(target_arch = "x86_64")]
mod avx512;
mod elementwise;
mod gemm;
mod linear;
mod panels;

pub use elementwise::{erf, gelu, gelu_scalar, layer_norm, silu, softmax};
pub use panels::{Panels, PANEL};

/// A strided read-only matrix: element (r, c) is `data[r·rs + c·cs]`.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// A row-major `rows × cols` matrix with row stride `rs`, starting at `data[0]`.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize, rs: usize) -> Self {
        Self { data, rows, cols, rs, cs: 1 }
    }

    fn end(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            0
        } else {
            (self.rows - 1) * self.rs + (self.cols - 1) * self.cs + 1
        }
    }
}

/// A strided mutable matrix.
pub struct MatMut<'a> {
    pub data: &'a mut [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> MatMut<'a> {
    pub fn rows(data: &'a mut [f32], rows: usize, cols: usize, rs: usize) -> Self {
        Self { data, rows, cols, rs, cs: 1 }
    }

    /// Sets every row to `row` (a bias), so that an accumulating product adds to it.
    pub fn fill_rows(&mut self, row: &[f32]) {
        assert_eq!(row.len(), self.cols);
        for r in 0..self.rows {
            for (c, &v) in row.iter().enumerate() {
                self.data[r * self.rs + c * self.cs] = v;
            }
        }
    }

    /// Adds `row` (a bias) to every row.
    pub fn add_rows(&mut self, row: &[f32]) {
        assert_eq!(row.len(), self.cols);
        for r in 0..self.rows {
            for (c, &v) in row.iter().enumerate() {
                self.data[r * self.rs + c * self.cs] += v;
            }
        }
    }
}

/// Multiply-adds below which a product runs on the calling thread.
const PARALLEL_WORK: usize = 1 << 20;

/// `dst = (accumulate ? dst : 0) + a·b`. On AVX-512 CPUs the products run in [`avx512`]'s tiles;
/// elsewhere row-major destinations are cut into row blocks that run in parallel (rayon), each a
/// single-threaded `gemm` call.
pub fn matmul(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool) {
    assert!(a.cols == b.rows, "matmul shapes do not agree");
    assert!(b.end() <= b.data.len(), "matmul operand out of bounds");
    #[cfg(target_arch = "x86_64")]
    if dst.cs == 1 && avx512::available() {
        let copy;
        let b = if b.cs == 1 {
            b
        } else {
            copy = row_major(b);
            Mat::rows(&copy, b.rows, b.cols, b.cols)
        };
        let ops = avx512::Ops { accumulate, bias: None, gelu: false };
        return tiles(dst, a, b.cols, avx512::Right::in_place(b), ops);
    }
    gemm::gemm_blocks(dst, a, b, accumulate)
}

/// Bounds checks, then the AVX-512 tiles (in parallel above [`PARALLEL_WORK`]).
#[cfg(target_arch = "x86_64")]
fn tiles(dst: MatMut<'_>, a: Mat<'_>, cols: usize, right: avx512::Right<'_>, ops: avx512::Ops<'_>) {
    check_views(&dst, &a, cols);
    let work = dst.rows * dst.cols * a.cols;
    if dst.rows > 0 && dst.cols > 0 {
        avx512::matmul(dst, a, right, ops, work >= PARALLEL_WORK);
    }
}

/// Panics unless `a`'s rows and `dst` fit their slices and agree with each other and `cols`.
fn check_views(dst: &MatMut<'_>, a: &Mat<'_>, cols: usize) {
    assert!(a.rows == dst.rows && cols == dst.cols, "matmul shapes do not agree");
    assert!(a.end() <= a.data.len(), "matmul operand out of bounds");
    let dst_end = if dst.rows == 0 || dst.cols == 0 {
        0
    } else {
        (dst.rows - 1) * dst.rs + (dst.cols - 1) * dst.cs + 1
    };
    assert!(dst_end <= dst.data.len(), "matmul destination out of bounds");
}

/// A copy of `b` with unit column stride.
#[cfg(target_arch = "x86_64")]
fn row_major(b: Mat<'_>) -> Vec<f32> {
    let mut out = Vec::with_capacity(b.rows * b.cols);
    for r in 0..b.rows {
        out.extend((0..b.cols).map(|c| b.data[r * b.rs + c * b.cs]));
    }
    out
}
