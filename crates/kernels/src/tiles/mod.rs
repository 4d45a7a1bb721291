//! Register-tiled matrix products for the network's shapes: a few hundred rows, a weight as the right
//! operand.
//!
//! `dst` is cut into tasks of up to [`TASK_ROWS`] rows × one [`PANEL`]-wide column panel, and a task into tiles
//! of `MR` rows × `NR` columns (12 × 32 on AVX-512, 6 × 16 on AVX2: a panel is one or two strips). A
//! tile keeps its accumulators in registers over the whole inner dimension: per step it loads one
//! `NR`-wide row of the right operand and broadcasts one value of each of its rows of `a`. `a` is read
//! through its strides; the right operand is either a weight packed once into contiguous panels
//! ([`Panels`]), which streams from memory at full speed, or a matrix read in place.
//!
//! Every output element is `bias + Σ_k a[r,k]·b[k,c]` (after `dst` when accumulating) as one fused
//! multiply-add per k in increasing k, whatever the path or thread count: AVX-512 and AVX2 give the
//! same bits.

mod avx2;
mod avx512;

use crate::team::SendPtr;
use crate::{Isa, Mat, MatMut, Ops, Panels, PANEL};

/// Most rows of `dst` per parallel task: a task's block of `a` (rows × [`KC`], 240 KiB) stays in L2
/// while every strip of its panel passes, and each block of the right operand, fetched once from memory,
/// serves all of them.
const TASK_ROWS: usize = 240;
/// Task heights are multiples of every tile's rows.
const ROW_QUANTUM: usize = 12;

/// Inner-dimension rows per block: a strip of them (16 KiB on AVX2, 32 on AVX-512) stays in L1 across
/// a task's tiles.
const KC: usize = 256;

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

    /// A matrix with contiguous columns, read in place (its last strip is read with lane masks).
    pub fn in_place(b: Mat<'a>) -> Self {
        debug_assert_eq!(b.cs, 1);
        Self { data: b.data, rs: b.rs, panel_step: PANEL }
    }
}

/// One tile's operands: `a` at the tile's first row, `b` and `c` at its first column.
pub(crate) struct Tile {
    pub k: usize,
    pub a: *const f32,
    pub a_rs: usize,
    pub a_cs: usize,
    pub b: *const f32,
    pub b_rs: usize,
    pub c: *mut f32,
    pub c_rs: usize,
    /// Columns of the tile (1..=NR; the lanes past them are masked).
    pub cols: usize,
    pub accumulate: bool,
    /// The bias at the tile's first column, or null.
    pub bias: *const f32,
    pub gelu: bool,
}

/// A tile kernel of one instruction set.
trait Kernel {
    /// Rows and columns of a full tile.
    const MR: usize;
    const NR: usize;
    /// # Safety
    /// The operands cover `mr` rows (1..=MR) and the tile's columns; the CPU has the instruction set.
    unsafe fn run(tile: &Tile, mr: usize);
}

/// `dst = gelu?((accumulate ? dst : 0) + bias + a·right)` on views that [`crate::product_on`] has
/// checked, with `dst.cs == 1`, on `isa` (one with tiles). Tasks run in parallel (`team::for_each`)
/// when `parallel`.
pub(crate) fn product(isa: Isa, dst: MatMut<'_>, a: Mat<'_>, right: Right<'_>, ops: Ops<'_>, parallel: bool) {
    match isa {
        Isa::Avx512 => run::<avx512::Avx512>(dst, a, right, ops, parallel),
        Isa::Avx2 => run::<avx2::Avx2>(dst, a, right, ops, parallel),
        _ => unreachable!("{isa} has no tiles"),
    }
}

fn run<K: Kernel>(dst: MatMut<'_>, a: Mat<'_>, right: Right<'_>, ops: Ops<'_>, parallel: bool) {
    let (rows, cols) = (dst.rows, dst.cols);
    let panels = cols.div_ceil(PANEL);
    let task_rows = rows.div_ceil(rows.div_ceil(TASK_ROWS)).next_multiple_of(ROW_QUANTUM);
    let tasks = rows.div_ceil(task_rows) * panels;
    let c = SendPtr(dst.data.as_mut_ptr());
    let task = |task: usize| {
        let (first_row, panel) = (task / panels * task_rows, task % panels);
        let last_row = rows.min(first_row + task_rows);
        // A block of KC rows of a strip of the panel stays in L1 while the task's rows stream past it;
        // later blocks add to what the earlier ones stored, which keeps each sum's order.
        for k0 in (0..a.cols.max(1)).step_by(KC) {
            let last = k0 + KC >= a.cols;
            for strip in (panel * PANEL..cols.min((panel + 1) * PANEL)).step_by(K::NR) {
                let mut r = first_row;
                while r < last_row {
                    let mr = K::MR.min(last_row - r);
                    // SAFETY: the tile's rows r..r+mr, inner indices k0..k0+KC and masked columns are
                    // inside all three operands (checked by the caller; panels are padded to whole
                    // panels), tasks write disjoint tiles of `dst`, and `product` was given a supported
                    // `isa`.
                    unsafe {
                        let tile = Tile {
                            k: KC.min(a.cols - k0),
                            a: a.data.as_ptr().add(r * a.rs + k0 * a.cs),
                            a_rs: a.rs,
                            a_cs: a.cs,
                            b: right
                                .data
                                .as_ptr()
                                .add(panel * right.panel_step + k0 * right.rs + strip % PANEL),
                            b_rs: right.rs,
                            c: c.get().add(r * dst.rs + strip),
                            c_rs: dst.rs,
                            cols: K::NR.min(cols - strip),
                            accumulate: ops.accumulate || k0 > 0,
                            bias: match ops.bias {
                                Some(b) if k0 == 0 => b.as_ptr().add(strip),
                                _ => std::ptr::null(),
                            },
                            gelu: ops.gelu && last,
                        };
                        K::run(&tile, mr);
                    }
                    r += mr;
                }
            }
        }
    };
    if parallel && tasks > 1 {
        crate::team::for_each(tasks, task);
    } else {
        (0..tasks).for_each(task);
    }
}

/// Calls `$tile.$kernel::<M>()` (or `::<M, $extra>`) for the tile's row count `$mr` in 1..=`$max` (a const generic per count
/// keeps the accumulators in registers).
macro_rules! by_rows {
    ($tile:expr, $mr:expr, $kernel:ident, [$($m:literal),*]) => {
        match $mr {
            $($m => $tile.$kernel::<$m>(),)*
            mr => unreachable!("tile rows {mr}"),
        }
    };
    ($tile:expr, $mr:expr, $kernel:ident, $extra:literal, [$($m:literal),*]) => {
        match $mr {
            $($m => $tile.$kernel::<$m, $extra>(),)*
            mr => unreachable!("tile rows {mr}"),
        }
    };
}
use by_rows;

impl Tile {
    /// GELU of the stored tile's `rows` rows, in place (in L1). Applied to the accumulators instead, it
    /// made LLVM keep them in memory. Inlined into each kernel, so it is vectorised for its features.
    #[inline(always)]
    unsafe fn gelu_stored(&self, rows: usize) {
        if self.gelu {
            for r in 0..rows {
                let row = std::slice::from_raw_parts_mut(self.c.add(r * self.c_rs), self.cols);
                row.iter_mut().for_each(|v| *v = crate::gelu_scalar(*v));
            }
        }
    }
}
