//! The AVX2 + FMA tile: 6 rows × 16 columns, 12 ymm accumulators (with 2 right-operand vectors and a
//! broadcast, 15 of the 16 registers), the shape of BLIS's Haswell and Zen kernels.

use super::{by_rows, Kernel, Tile};
use std::arch::x86_64::*;

/// Right-operand rows requested ahead of the one in use.
const PREFETCH_ROWS: usize = 16;

pub(super) struct Avx2;

impl Kernel for Avx2 {
    const MR: usize = 6;
    const NR: usize = 16;
    unsafe fn run(tile: &Tile, mr: usize) {
        if tile.cols == Self::NR {
            by_rows!(tile, mr, avx2, false, [6, 5, 4, 3, 2, 1])
        } else {
            by_rows!(tile, mr, avx2, true, [6, 5, 4, 3, 2, 1])
        }
    }
}

/// Lane masks of the two column vectors of a tile `width` columns wide (all lanes below `width` set).
#[target_feature(enable = "avx2")]
#[inline]
fn masks(width: usize) -> [__m256i; 2] {
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let w = width as i32;
    [_mm256_cmpgt_epi32(_mm256_set1_epi32(w), lanes), _mm256_cmpgt_epi32(_mm256_set1_epi32(w - 8), lanes)]
}

/// The 16 values at `p`, only the lanes of `m` read when `MASKED` (the others are zero).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn load<const MASKED: bool>(p: *const f32, m: &[__m256i; 2]) -> [__m256; 2] {
    if MASKED {
        [_mm256_maskload_ps(p, m[0]), _mm256_maskload_ps(p.add(8), m[1])]
    } else {
        [_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8))]
    }
}

impl Tile {
    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2<const M: usize, const MASKED: bool>(&self) {
        let m = masks(self.cols);
        let mut acc = [[_mm256_setzero_ps(); 2]; M];
        if self.accumulate {
            for (r, acc) in acc.iter_mut().enumerate() {
                *acc = load::<MASKED>(self.c.add(r * self.c_rs), &m);
            }
        }
        if !self.bias.is_null() {
            let bias = load::<MASKED>(self.bias, &m);
            for acc in acc.iter_mut() {
                *acc = [_mm256_add_ps(acc[0], bias[0]), _mm256_add_ps(acc[1], bias[1])];
            }
        }
        for kk in 0..self.k {
            let b = self.b.add(kk * self.b_rs);
            // The first tile of a strip reads the weight from L3 or memory: ask for it ahead, with the
            // next strip's half of a packed row.
            let ahead = b.wrapping_add(PREFETCH_ROWS * self.b_rs) as *const i8;
            _mm_prefetch::<_MM_HINT_T0>(ahead);
            _mm_prefetch::<_MM_HINT_T0>(ahead.wrapping_add(64));
            let [b0, b1] = load::<MASKED>(b, &m);
            let a = self.a.add(kk * self.a_cs);
            for (r, acc) in acc.iter_mut().enumerate() {
                let av = _mm256_broadcast_ss(&*a.add(r * self.a_rs));
                acc[0] = _mm256_fmadd_ps(av, b0, acc[0]);
                acc[1] = _mm256_fmadd_ps(av, b1, acc[1]);
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let c = self.c.add(r * self.c_rs);
            if MASKED {
                _mm256_maskstore_ps(c, m[0], acc[0]);
                _mm256_maskstore_ps(c.add(8), m[1], acc[1]);
            } else {
                _mm256_storeu_ps(c, acc[0]);
                _mm256_storeu_ps(c.add(8), acc[1]);
            }
        }
        self.gelu_stored(M);
    }
}
