//! Weights packed once into the column panels that the product tiles stream.

use crate::Mat;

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
    pub fn pack(b: Mat<'_>) -> Self {
        let panels = b.cols.div_ceil(PANEL);
        let mut out = Self::zeros(b.rows, b.cols);
        let dst = &mut out.buf[out.offset..];
        for p in 0..panels {
            let width = PANEL.min(b.cols - p * PANEL);
            let panel = &mut dst[p * b.rows * PANEL..][..b.rows * PANEL];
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
        }
        out
    }

    fn zeros(rows: usize, cols: usize) -> Self {
        let len = rows * cols.div_ceil(PANEL) * PANEL;
        let buf = vec![0.0f32; len + 15];
        let offset = (16 - (buf.as_ptr() as usize % 64) / 4) % 16;
        Self { rows, cols, buf, offset }
    }

    /// The panels, one after another.
    pub fn as_slice(&self) -> &[f32] {
        &self.buf[self.offset..self.offset + self.rows * self.cols.div_ceil(PANEL) * PANEL]
    }
}

impl Clone for Panels {
    /// A copy on its own cache-line boundary.
    fn clone(&self) -> Self {
        let mut out = Self::zeros(self.rows, self.cols);
        let offset = out.offset;
        out.buf[offset..offset + self.as_slice().len()].copy_from_slice(self.as_slice());
        out
    }
}
