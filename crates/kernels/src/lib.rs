//! The CPU kernels of the denoiser, its training tape and WavLM: strided f32 matrix products, LayerNorm,
//! erf and GELU, SiLU, softmax, and the thread team that runs them.
//!
//! Every kernel exists for three instruction sets ([`Isa`]): AVX-512F, AVX2 with FMA, and portable code.
//! The best one this CPU has is chosen once per process; `OHGESTURE_KERNELS=avx512|avx2|portable` forces
//! one, so that every path can be tested on any machine that has it. Products run in register tiles on
//! the two x86 paths (the `tiles` module: 12 × 32 outputs on AVX-512, 6 × 16 on AVX2, each output one dot product
//! in inner-dimension order, so the two give the same bits), and through the `gemm` crate on the
//! portable path.
//!
//! Matrices are f32 views with explicit row and column strides, in elements ([`Mat`], [`MatMut`]).

#[macro_use]
mod vectorise;
mod elementwise;
mod gemm;
mod isa;
mod panels;
#[cfg(test)]
mod products_tests;
pub mod team;
#[cfg(target_arch = "x86_64")]
mod tiles;

pub use elementwise::{
    dot, erf, exp_nonpositive, gelu, gelu_scalar, layer_norm, row_moments, silu, softmax, softmax_lanes,
    softmax_scaled, sum_lanes,
};
pub use isa::Isa;
pub use panels::{Panels, PANEL};

/// A strided read-only matrix: element (r, c) is `data[r·rs + c·cs]`.
#[derive(Clone, Copy, Debug)]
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

    /// The transpose (a view of the same elements).
    pub fn t(self) -> Self {
        Self { rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs, ..self }
    }

    /// One past the last element index the view touches.
    fn end(&self) -> usize {
        span(self.rows, self.cols, self.rs, self.cs)
    }
}

fn span(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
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
        self.each_row(row, |d, v| *d = v)
    }

    /// Adds `row` (a bias) to every row.
    pub fn add_rows(&mut self, row: &[f32]) {
        self.each_row(row, |d, v| *d += v)
    }

    fn each_row(&mut self, row: &[f32], f: impl Fn(&mut f32, f32)) {
        assert_eq!(row.len(), self.cols);
        for r in 0..self.rows {
            for (c, &v) in row.iter().enumerate() {
                f(&mut self.data[r * self.rs + c * self.cs], v);
            }
        }
    }

    fn end(&self) -> usize {
        span(self.rows, self.cols, self.rs, self.cs)
    }
}

/// The right operand of [`product`]: a `k × n` matrix, and the same matrix packed into [`Panels`] from
/// panel `first` where it was (a weight, packed once at load time).
#[derive(Clone, Copy)]
pub struct Weight<'a> {
    pub mat: Mat<'a>,
    pub packed: Option<(&'a Panels, usize)>,
}

impl<'a> From<Mat<'a>> for Weight<'a> {
    fn from(mat: Mat<'a>) -> Self {
        Self { mat, packed: None }
    }
}

/// What a product starts from and what it applies before storing.
#[derive(Clone, Copy, Default)]
pub struct Ops<'a> {
    /// Start from `dst` (else from zero).
    pub accumulate: bool,
    /// Added to every row, `dst.cols` values.
    pub bias: Option<&'a [f32]>,
    /// Exact GELU of the sum.
    pub gelu: bool,
}

/// Rows of `dst` from which an unpacked right operand is packed for the tiles first (always, when its
/// columns are not contiguous): the copy costs what 1/rows of the product does, and contiguous panels
/// stream where a matrix with a long row stride (say 4 KiB) thrashes a few cache sets.
#[cfg(target_arch = "x86_64")]
const PACK_ROWS: usize = 48;

#[cfg(target_arch = "x86_64")]
thread_local! {
    /// The panels into which this thread packs the right operands of its products, kept between calls:
    /// a training step packs its activations and its weights' transposes tens of times, and a fresh
    /// buffer each time cost its allocation, zeroing and page faults (13 % of a step of the demo's
    /// network on a Zen 3).
    static PACKED_HERE: std::cell::Cell<Option<Panels>> = const { std::cell::Cell::new(None) };
}

/// Multiply-adds below which a product runs on the calling thread.
const PARALLEL_WORK: usize = 1 << 20;

/// `dst = (accumulate ? dst : 0) + a·b`, on this process's [`Isa`].
pub fn matmul(dst: MatMut<'_>, a: Mat<'_>, b: Mat<'_>, accumulate: bool) {
    product(dst, a, b.into(), Ops { accumulate, bias: None, gelu: false })
}

/// `dst = gelu?((accumulate ? dst : 0) + bias + a·w)` on this process's [`Isa`]: one pass in the tiles
/// of the x86 paths (from the panels where `w` is packed), else a bias pass, `gemm` and a GELU pass.
/// Panics on shapes that disagree or views outside their slices (a caller's bug, not bad input).
pub fn product(dst: MatMut<'_>, a: Mat<'_>, w: Weight<'_>, ops: Ops<'_>) {
    product_on(Isa::current(), dst, a, w, ops)
}

/// [`product`] on a given instruction set (which this CPU must have).
pub fn product_on(isa: Isa, dst: MatMut<'_>, a: Mat<'_>, w: Weight<'_>, ops: Ops<'_>) {
    let b = w.mat;
    assert!(a.cols == b.rows && a.rows == dst.rows && b.cols == dst.cols, "matmul shapes do not agree");
    assert!(a.end() <= a.data.len() && b.end() <= b.data.len(), "matmul operand out of bounds");
    assert!(dst.end() <= dst.data.len(), "matmul destination out of bounds");
    assert!(ops.bias.is_none_or(|bias| bias.len() == dst.cols), "bias of {} columns", dst.cols);
    assert!(isa.supported(), "this CPU lacks {isa}");
    if dst.rows == 0 || dst.cols == 0 {
        return;
    }
    let parallel = dst.rows * dst.cols * a.cols >= PARALLEL_WORK;
    #[cfg(target_arch = "x86_64")]
    if isa.has_tiles() && dst.cs == 1 {
        let mut scratch = None;
        let right = match w.packed {
            Some((panels, first)) => {
                let fits = panels.rows == b.rows && first * PANEL + b.cols <= panels.cols;
                assert!(
                    fits,
                    "a {}×{} product from packed panels of {}×{}",
                    b.rows, b.cols, panels.rows, panels.cols
                );
                tiles::Right::packed(panels, first)
            }
            None if b.cs == 1 && dst.rows < PACK_ROWS => tiles::Right::in_place(b),
            None => {
                // Empty panels where a product on this thread is already using the kept ones.
                let kept = PACKED_HERE.take().unwrap_or_else(Panels::empty);
                let panels = scratch.insert(kept);
                panels.pack_into(b);
                tiles::Right::packed(panels, 0)
            }
        };
        tiles::product(isa, dst, a, right, ops, parallel);
        if let Some(panels) = scratch {
            PACKED_HERE.set(Some(panels));
        }
        return;
    }
    gemm::product(dst, a, b, ops, parallel)
}
