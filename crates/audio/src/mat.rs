//! The crate's plain matrix type.

/// A row-major matrix (rows × cols) of `f32` (features and activations, time-major: frames ×
/// channels) or `f64` (spectra, bins or bands × frames, as librosa lays them out).
#[derive(Debug, Clone, PartialEq)]
pub struct Mat<T = f32> {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<T>,
}

impl<T: Copy + Default> Mat<T> {
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![T::default(); rows * cols] }
    }

    pub fn row(&self, r: usize) -> &[T] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }

    pub fn get(&self, r: usize, c: usize) -> T {
        self.data[r * self.cols + c]
    }

    pub fn set(&mut self, r: usize, c: usize, v: T) {
        self.data[r * self.cols + c] = v;
    }
}

impl Mat<f32> {
    /// The matrix as a row-major view for the CPU kernels.
    pub fn view(&self) -> kernels::Mat<'_> {
        kernels::Mat::rows(&self.data, self.rows, self.cols, self.cols)
    }

    /// The matrix as a mutable row-major view for the CPU kernels.
    pub fn view_mut(&mut self) -> kernels::MatMut<'_> {
        kernels::MatMut::rows(&mut self.data, self.rows, self.cols, self.cols)
    }
}

impl Mat<f64> {
    /// The values as f32, in the same order.
    pub fn to_f32(&self) -> Vec<f32> {
        self.data.iter().map(|&v| v as f32).collect()
    }
}
