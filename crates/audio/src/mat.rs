//! The crate's plain matrix type.

/// A row-major f32 matrix (rows × cols). Features and activations are time-major: (frames × channels).
#[derive(Debug, Clone, PartialEq)]
pub struct Mat {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f32>,
}

impl Mat {
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }

    /// The matrix as a row-major view for the CPU kernels.
    pub fn view(&self) -> kernels::Mat<'_> {
        kernels::Mat::rows(&self.data, self.rows, self.cols, self.cols)
    }

    /// The matrix as a mutable row-major view for the CPU kernels.
    pub fn view_mut(&mut self) -> kernels::MatMut<'_> {
        kernels::MatMut::rows(&mut self.data, self.rows, self.cols, self.cols)
    }
}
