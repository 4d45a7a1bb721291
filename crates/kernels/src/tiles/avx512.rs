//! The AVX-512F tile: 12 rows × 32 columns, 24 zmm accumulators (with 2 right-operand vectors and a
//! broadcast, 27 of the 32 registers).

use super::{by_rows, Kernel, Tile};
use std::arch::x86_64::*;

/// Right-operand rows requested ahead of the one in use.
const PREFETCH_ROWS: usize = 16;

pub(super) struct Avx512;

impl Kernel for Avx512 {
    const MR: usize = 12;
    const NR: usize = 32;
    unsafe fn run(tile: &Tile, mr: usize) {
        by_rows!(tile, mr, avx512, [12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1])
    }
}

/// Lane masks of the two column vectors of a tile `width` columns wide.
fn masks(width: usize) -> [u16; 2] {
    let lanes = |n: usize| if n >= 16 { u16::MAX } else { (1u16 << n) - 1 };
    [lanes(width), lanes(width.saturating_sub(16))]
}

impl Tile {
    #[target_feature(enable = "avx512f")]
    unsafe fn avx512<const M: usize>(&self) {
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
        self.gelu_stored(M);
    }
}
