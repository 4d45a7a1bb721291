//! An AVX-512 matrix multiply for the network's shapes: a few hundred rows, a weight as the right operand.
//!
//! `dst` is cut into tiles of [`MR`] rows × [`PANEL`] columns. A tile keeps its 2·MR accumulators in
//! registers over the whole inner dimension: per step it loads one 32-wide row of the right operand and
//! broadcasts one value of each of its rows of `a`. `a` is read through its strides; the right operand
//! is either a weight packed once into contiguous panels ([`Panels`]), which streams from memory at full
//! speed, or a matrix read in place (copied first if its columns are not contiguous).

use crate::kernels::{gelu_scalar, Mat, MatMut, Panels, PANEL};
use crate::team::SendPtr;
use std::arch::x86_64::*;

/// Rows of a tile: 2·12 accumulators, 2 right-operand vectors and a broadcast fit the 32 vector registers.
const MR: usize = 12;
/// Right-operand rows requested ahead of the one in use.
const PREFETCH_ROWS: usize = 16;
/// Rows of `dst` per parallel task, a multiple of [`MR`] (a task's rows of `a` stay in L2 across tiles).
const TASK_ROWS: usize = 8 * MR;

/// Whether this CPU runs [`matmul`].
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f")
}

/// The right operand as the tiles read it: panel `p`, row `k` starts at `data[p·panel_step + k·rs]`.
#[derive(Clone, Copy)]
pub struct Right<'a> {
    data: &'a [f32],
    rs: usize,
    panel_step: usize,
}

impl<'a> Right<'a> {
    /// Panels packed by [`Panels::pack`], from panel `first`.
    pub fn packed(p: &'a Panels, first: usize) -> Self {
        let panel_step = p.rows * PANEL;
        Self { data: &p.as_slice()[first * panel_step..], rs: PANEL, panel_step }
    }

    /// A matrix with contiguous columns, read in place (its last panel is read with lane masks).
    pub fn in_place(b: Mat<'a>) -> Self {
        debug_assert_eq!(b.cs, 1);
        Self { data: b.data, rs: b.rs, panel_step: PANEL }
    }
}

/// What a product starts from and what it applies before storing.
#[derive(Clone, Copy)]
pub struct Ops<'a> {
    /// Start from `dst` (else from zero).
    pub accumulate: bool,
    /// Added to every row, `dst.cols` values.
    pub bias: Option<&'a [f32]>,
    /// Exact GELU of the sum.
    pub gelu: bool,
}

/// `dst = gelu?((accumulate ? dst : 0) + bias + a·right)` on views that `kernels::matmul` has
/// bounds-checked, with `dst.cs == 1` and `dst.cols` the right operand's columns. Tasks of
/// [`TASK_ROWS`] rows × one panel run in parallel (`team::for_each`) when `parallel`. Each output element
/// is one dot product in inner-dimension order, so the result does not depend on the thread count.
pub fn matmul(dst: MatMut<'_>, a: Mat<'_>, right: Right<'_>, ops: Ops<'_>, parallel: bool) {
    debug_assert!(available() && dst.cs == 1 && ops.bias.is_none_or(|b| b.len() == dst.cols));
    let (rows, cols) = (dst.rows, dst.cols);
    let panels = cols.div_ceil(PANEL);
    let tasks = rows.div_ceil(TASK_ROWS) * panels;
    let c = SendPtr(dst.data.as_mut_ptr());
    let run = |task: usize| {
        let (first_row, panel) = (task / panels * TASK_ROWS, task % panels);
        let col = panel * PANEL;
        let width = PANEL.min(cols - col);
        let mut r = first_row;
        while r < rows.min(first_row + TASK_ROWS) {
            let mr = MR.min(rows - r);
            // SAFETY: the tile's rows r..r+mr and its masked columns are inside all three operands
            // (checked by the caller, and panels are padded to whole panels), tasks write disjoint tiles
            // of `dst`, and the CPU has AVX-512F.
            unsafe {
                let tile = Tile {
                    k: a.cols,
                    a: a.data.as_ptr().add(r * a.rs),
                    a_rs: a.rs,
                    a_cs: a.cs,
                    b: right.data.as_ptr().add(panel * right.panel_step),
                    b_rs: right.rs,
                    c: c.get().add(r * dst.rs + col),
                    c_rs: dst.rs,
                    cols: width,
                    accumulate: ops.accumulate,
                    bias: ops.bias.map_or(std::ptr::null(), |b| b.as_ptr().add(col)),
                    gelu: ops.gelu,
                };
                tile.run(mr);
            }
            r += mr;
        }
    };
    if parallel && tasks > 1 {
        crate::team::for_each(tasks, run);
    } else {
        (0..tasks).for_each(run);
    }
}

/// Lane masks of the two column vectors of a tile `width` columns wide.
fn masks(width: usize) -> [u16; 2] {
    let lanes = |n: usize| if n >= 16 { u16::MAX } else { (1u16 << n) - 1 };
    [lanes(width), lanes(width.saturating_sub(16))]
}

/// One tile's operands: `a` at the tile's first row, `b` and `c` at its first column.
struct Tile {
    k: usize,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    b: *const f32,
    b_rs: usize,
    c: *mut f32,
    c_rs: usize,
    /// Columns of the tile (1..=PANEL; the lanes past them are masked).
    cols: usize,
    accumulate: bool,
    /// The bias at the tile's first column, or null.
    bias: *const f32,
    gelu: bool,
}

impl Tile {
    /// # Safety
    /// The operands cover `mr` rows (1..=MR) and the masked columns; the CPU has AVX-512F.
    unsafe fn run(&self, mr: usize) {
        match mr {
            12 => self.kernel::<12>(),
            11 => self.kernel::<11>(),
            10 => self.kernel::<10>(),
            9 => self.kernel::<9>(),
            8 => self.kernel::<8>(),
            7 => self.kernel::<7>(),
            6 => self.kernel::<6>(),
            5 => self.kernel::<5>(),
            4 => self.kernel::<4>(),
            3 => self.kernel::<3>(),
            2 => self.kernel::<2>(),
            1 => self.kernel::<1>(),
            _ => unreachable!("tile rows {mr}"),
        }
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn kernel<const M: usize>(&self) {
        let [m0, m1] = masks(self.cols);
        let mut acc = [[_mm512_setzero_ps(); 2]; M];
        if self.accumulate {
            for (r, acc) in acc.iter_mut().enumerate() {
                let c = self.c.add(r * self.c_rs);
                *acc = [_mm512_maskz_loadu_ps(m0, c), _mm512_maskz_loadu_ps(m1, c.add(16))];
            }
        }
        if !self.bias.is_null() {
            let bias = [_mm512_maskz_loadu_ps(m0, self.bias), _mm512_maskz_loadu_ps(m1, self.bias.add(16))];
            for acc in acc.iter_mut() {
                *acc = [_mm512_add_ps(acc[0], bias[0]), _mm512_add_ps(acc[1], bias[1])];
            }
        }
        for kk in 0..self.k {
            let b = self.b.add(kk * self.b_rs);
            // The first tile of a panel reads the weight from L3 or memory: ask for it ahead.
            let ahead = b.wrapping_add(PREFETCH_ROWS * self.b_rs) as *const i8;
            _mm_prefetch::<_MM_HINT_T0>(ahead);
            _mm_prefetch::<_MM_HINT_T0>(ahead.wrapping_add(64));
            let b0 = _mm512_maskz_loadu_ps(m0, b);
            let b1 = _mm512_maskz_loadu_ps(m1, b.add(16));
            let a = self.a.add(kk * self.a_cs);
            for (r, acc) in acc.iter_mut().enumerate() {
                let av = _mm512_set1_ps(*a.add(r * self.a_rs));
                acc[0] = _mm512_fmadd_ps(av, b0, acc[0]);
                acc[1] = _mm512_fmadd_ps(av, b1, acc[1]);
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let c = self.c.add(r * self.c_rs);
            _mm512_mask_storeu_ps(c, m0, acc[0]);
            _mm512_mask_storeu_ps(c.add(16), m1, acc[1]);
        }
        // On the stored tile (in L1): applied to the accumulators, it made LLVM keep them in memory.
        if self.gelu {
            for r in 0..M {
                let row = std::slice::from_raw_parts_mut(self.c.add(r * self.c_rs), self.cols);
                row.iter_mut().for_each(|v| *v = gelu_scalar(*v));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::matmul;
    use crate::Linear;

    /// Deterministic values in [−1, 1).
    fn values(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
            })
            .collect()
    }

    fn at(x: Mat<'_>, r: usize, c: usize) -> f64 {
        x.data[r * x.rs + c * x.cs] as f64
    }

    /// Row and column counts around the tile and panel sizes.
    const SHAPES: [(usize, usize, usize); 5] =
        [(1, 1, 1), (13, 33, 7), (89, 256, 64), (97, 17, 300), (25, 48, 5)];

    #[test]
    fn products_match_f64_on_every_tile_edge_and_stride() {
        if !available() {
            return eprintln!("skipped: this CPU has no AVX-512F");
        }
        for (m, n, k) in SHAPES {
            for (a_col_major, b_transposed, accumulate) in
                [(false, false, false), (true, false, true), (false, true, true), (true, true, false)]
            {
                let (a_data, b_data) = (values(m * k, 1), values(k * (n + 3), 2));
                let a = if a_col_major {
                    Mat { data: &a_data, rows: m, cols: k, rs: 1, cs: m }
                } else {
                    Mat::rows(&a_data, m, k, k)
                };
                let b = if b_transposed {
                    Mat { data: &b_data, rows: k, cols: n, rs: 1, cs: k }
                } else {
                    Mat::rows(&b_data, k, n, n + 3)
                };
                let ld = n + 5;
                let start = values(m * ld, 3);
                let mut c = start.clone();
                matmul(MatMut::rows(&mut c, m, n, ld), a, b, accumulate);
                for r in 0..m {
                    for j in 0..ld {
                        let base = if accumulate || j >= n { start[r * ld + j] as f64 } else { 0.0 };
                        let dot = if j < n { (0..k).map(|i| at(a, r, i) * at(b, i, j)).sum() } else { 0.0 };
                        let got = c[r * ld + j] as f64;
                        assert!(
                            (got - base - dot).abs() < 1e-4,
                            "({m},{n},{k}) [{r},{j}]: {got} vs {}",
                            base + dot
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn packed_and_in_place_weights_give_bias_gelu_and_column_ranges_alike() {
        if !available() {
            return eprintln!("skipped: this CPU has no AVX-512F");
        }
        for (m, n, k) in SHAPES {
            let ld = n + 16;
            let mut lin =
                Linear { d_in: k, d_out: n, ld, w: values(k * ld, 4), b: values(n, 5), panels: None };
            let x_data = values(m * k, 6);
            let x = Mat::rows(&x_data, m, k, k);
            // (first column, columns, accumulate, gelu)
            let first = if n > 32 { 32 } else { 0 };
            for (first, cols, accumulate, gelu) in [(0, n, false, true), (first, n - first, true, false)] {
                let start = values(m * cols, 7);
                let want: Vec<f64> = (0..m * cols)
                    .map(|i| {
                        let (r, j) = (i / cols, first + i % cols);
                        let base = if accumulate { start[i] as f64 } else { 0.0 };
                        let dot: f64 = (0..k).map(|q| at(x, r, q) * lin.w[q * ld + j] as f64).sum();
                        let y = base + dot + lin.b[j] as f64;
                        if gelu {
                            0.5 * y * (1.0 + libm::erf(y / std::f64::consts::SQRT_2))
                        } else {
                            y
                        }
                    })
                    .collect();
                for packed in [false, true] {
                    if packed {
                        lin.pack();
                    }
                    let mut out = start.clone();
                    lin.columns(x, MatMut::rows(&mut out, m, cols, cols), first, accumulate, gelu);
                    for (i, (&got, want)) in out.iter().zip(&want).enumerate() {
                        assert!(
                            (got as f64 - want).abs() < 1e-4,
                            "({m},{n},{k}) packed {packed} first {first} [{i}]: {got} vs {want}"
                        );
                    }
                }
                lin.panels = None;
            }
        }
    }
}
