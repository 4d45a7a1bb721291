//! Weights packed once into the column panels that the product tiles stream.

use crate::Mat;

/// Elements from which panels are packed in parallel.
const PARALLEL_LEN: usize = 1 << 16;

/// Columns per packed panel: one AVX-512 tile, two AVX2 tiles side by side.
pub const PANEL: usize = 32;

/// A `rows × cols` matrix as ⌈cols / PANEL⌉ contiguous panels, each `rows × PANEL` row-major with zeros
/// past `cols`, starting on a 64-byte boundary: the layout in which the tiles stream a weight.
#[derive(Debug)]
pub struct Panels {
    pub rows: usize,
    pub cols: usize,
    buf: Vec<f32>,
    /// Index of the first element in `buf`, the first on a cache line.
    offset: usize,
}

impl Panels {
    /// No panels yet: a buffer for [`Self::pack_into`] to grow.
    pub const fn empty() -> Self {
        Self { rows: 0, cols: 0, buf: Vec::new(), offset: 0 }
    }

    pub fn pack(b: Mat<'_>) -> Self {
        let mut out = Self::empty();
        out.pack_into(b);
        out
    }

    /// Packs `b` into these panels, reusing their buffer (it only grows): what a product that packs its
    /// right operand on every call uses, so that it neither allocates nor zeroes a fresh buffer each time.
    pub fn pack_into(&mut self, b: Mat<'_>) {
        let panels = b.cols.div_ceil(PANEL);
        let len = b.rows * panels * PANEL;
        if self.buf.len() < len + 15 {
            self.buf = vec![0.0f32; len + 15];
        }
        (self.rows, self.cols) = (b.rows, b.cols);
        self.offset = aligned_offset(&self.buf);
        let dst = &mut self.buf[self.offset..][..len];
        let pack = |p: usize, panel: &mut [f32]| {
            let width = PANEL.min(b.cols - p * PANEL);
            let first = p * PANEL * b.cs;
            // Read along the source's contiguous axis (a transposed PyTorch weight has unit row stride).
            if b.cs == 1 {
                for (r, row) in panel.chunks_exact_mut(PANEL).enumerate() {
                    row[..width].copy_from_slice(&b.data[r * b.rs + first..][..width]);
                }
            } else {
                for c in 0..width {
                    let column = &b.data[first + c * b.cs..];
                    for (r, row) in panel.chunks_exact_mut(PANEL).enumerate() {
                        row[c] = column[r * b.rs];
                    }
                }
            }
            if width < PANEL {
                panel.chunks_exact_mut(PANEL).for_each(|row| row[width..].fill(0.0));
            }
        };
        let panel_len = (b.rows * PANEL).max(1);
        // A training step packs activations of megabytes: on one thread, the others would wait.
        if len >= PARALLEL_LEN && panels > 1 {
            crate::team::for_each_chunk_mut(dst, panel_len, pack);
        } else {
            dst.chunks_exact_mut(panel_len).enumerate().for_each(|(p, panel)| pack(p, panel));
        }
    }

    /// The panels, one after another.
    pub fn as_slice(&self) -> &[f32] {
        &self.buf[self.offset..self.offset + self.rows * self.cols.div_ceil(PANEL) * PANEL]
    }
}

impl Clone for Panels {
    /// A copy on its own cache-line boundary.
    fn clone(&self) -> Self {
        let panels = self.as_slice();
        let buf = vec![0.0f32; panels.len() + 15];
        let offset = aligned_offset(&buf);
        let mut out = Self { rows: self.rows, cols: self.cols, buf, offset };
        out.buf[offset..][..panels.len()].copy_from_slice(panels);
        out
    }
}

/// The first index of `buf` on a 64-byte boundary (a buffer holds 15 elements more than its panels for it).
fn aligned_offset(buf: &[f32]) -> usize {
    (16 - (buf.as_ptr() as usize % 64) / 4) % 16
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Element (r, c) of packed panels, or of their zero padding past `cols`.
    fn at(p: &Panels, r: usize, c: usize) -> f32 {
        p.as_slice()[(c / PANEL) * p.rows * PANEL + r * PANEL + c % PANEL]
    }

    #[test]
    fn panels_packed_into_a_used_buffer_equal_fresh_ones() {
        // Large enough to pack in parallel, then a transposed view with a partial last panel.
        let big: Vec<f32> = (0..300 * 301).map(|i| i as f32).collect();
        let big_mat = Mat::rows(&big, 300, 300, 301);
        let mut panels = Panels::pack(big_mat);
        assert_eq!(at(&panels, 299, 299), big[299 * 301 + 299]);
        assert_eq!(at(&panels, 7, 301), 0.0, "padding");
        let small: Vec<f32> = (0..40 * 37).map(|i| -(i as f32)).collect();
        let small_t = Mat::rows(&small, 40, 37, 37).t();
        panels.pack_into(small_t);
        assert_eq!(panels.as_slice(), Panels::pack(small_t).as_slice());
        assert_eq!((panels.rows, panels.cols), (37, 40));
        for (r, c) in [(0, 0), (36, 39), (5, 33)] {
            assert_eq!(at(&panels, r, c), small[c * 37 + r]);
        }
        assert!((40..2 * PANEL).all(|c| at(&panels, 3, c) == 0.0), "stale values left in the padding");
        assert_eq!(panels.as_slice().as_ptr() as usize % 64, 0);
    }
}
