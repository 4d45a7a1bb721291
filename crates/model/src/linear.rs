//! A Linear layer's products: bias, weight (packed or in place) and an optional GELU in one pass.

use crate::kernels::{product, Isa, Mat, MatMut, Ops, Panels, Weight, PANEL};
use crate::weights::Linear;

impl Linear {
    /// The weight as a `[d_in, d_out]` matrix.
    pub fn w_mat(&self) -> Mat<'_> {
        Mat::rows(&self.w, self.d_in, self.d_out, self.ld)
    }

    /// Packs the weight into [`Panels`] for the tiled products of inference, where this process's
    /// kernels have tiles ([`Isa::has_tiles`]). The panels are a copy: a `w` changed afterwards
    /// (training) must be packed again, which reuses their buffer.
    pub fn pack(&mut self) {
        if Isa::current().has_tiles() {
            let w = Mat::rows(&self.w, self.d_in, self.d_out, self.ld);
            match &mut self.panels {
                Some(panels) => panels.pack_into(w),
                None => self.panels = Some(Panels::pack(w)),
            }
        }
    }

    /// `dst = x·W + b` for the rows of `x`.
    pub fn apply(&self, x: Mat<'_>, dst: MatMut<'_>) {
        self.columns(x, dst, 0, false, false)
    }

    /// `dst += x·W + b` for the rows of `x`.
    pub fn apply_add(&self, x: Mat<'_>, dst: MatMut<'_>) {
        self.columns(x, dst, 0, true, false)
    }

    /// `dst = GELU(x·W + b)` (exact GELU) for the rows of `x`.
    pub fn apply_gelu(&self, x: Mat<'_>, dst: MatMut<'_>) {
        self.columns(x, dst, 0, false, true)
    }

    /// `dst = (accumulate ? dst : 0) + x·W[:, cols] + b[cols]`, `cols = first..first + dst.cols`, with a
    /// GELU on top when `gelu` ([`product`]: from the panels when packed and `first` is on a panel).
    pub fn columns(&self, x: Mat<'_>, dst: MatMut<'_>, first: usize, accumulate: bool, gelu: bool) {
        let cols = first..first + dst.cols;
        assert!(cols.end <= self.d_out, "columns {cols:?} of a {}-column weight", self.d_out);
        let w = self.w_mat();
        let mat = Mat { data: &w.data[first..], cols: dst.cols, ..w };
        let packed = self.panels.as_ref().filter(|_| first.is_multiple_of(PANEL)).map(|p| (p, first / PANEL));
        let ops = Ops { accumulate, bias: Some(&self.b[cols]), gelu };
        product(dst, x, Weight { mat, packed }, ops)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::gelu_scalar;

    #[test]
    fn strided_matmul_matches_naive() {
        // a: 3×2 stored transposed (column-major), b: 2×4 row-major, dst accumulates onto a bias.
        let a_t = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // a = [[1,4],[2,5],[3,6]]
        let b = [1.0, 0.0, -1.0, 2.0, 0.5, 1.0, 1.0, 0.0];
        let lin =
            Linear { d_in: 2, d_out: 4, ld: 4, w: b.to_vec(), b: vec![10.0, 20.0, 30.0, 40.0], panels: None };
        let mut out = vec![0.0; 12];
        lin.apply(Mat { data: &a_t, rows: 3, cols: 2, rs: 1, cs: 3 }, MatMut::rows(&mut out, 3, 4, 4));
        for r in 0..3 {
            for c in 0..4 {
                let want = lin.b[c] + a_t[r] * b[c] + a_t[3 + r] * b[4 + c];
                assert!((out[r * 4 + c] - want).abs() < 1e-6, "({r},{c}) {} vs {want}", out[r * 4 + c]);
            }
        }
    }

    /// A column-major destination takes the portable path: bias pass, `gemm`, GELU pass.
    #[test]
    fn columns_into_a_strided_destination_add_bias_and_gelu() {
        let (rows, k, n, first) = (5, 3, 7, 2);
        let w: Vec<f32> = (0..k * 9).map(|i| ((i * 37) % 11) as f32 * 0.1 - 0.5).collect();
        let lin =
            Linear { d_in: k, d_out: 9, ld: 9, w, b: (0..9).map(|i| i as f32 * 0.1).collect(), panels: None };
        let x: Vec<f32> = (0..rows * k).map(|i| ((i * 13) % 7) as f32 * 0.2 - 0.6).collect();
        let start: Vec<f32> = (0..rows * n).map(|i| i as f32 * 0.01).collect();
        for (accumulate, gelu) in [(false, true), (true, false)] {
            let mut out = start.clone();
            let dst = MatMut { data: &mut out, rows, cols: n, rs: 1, cs: rows };
            lin.columns(Mat::rows(&x, rows, k, k), dst, first, accumulate, gelu);
            for r in 0..rows {
                for c in 0..n {
                    let j = first + c;
                    let dot: f32 = (0..k).map(|q| x[r * k + q] * lin.w[q * 9 + j]).sum();
                    let base = if accumulate { start[c * rows + r] } else { 0.0 };
                    let y = base + dot + lin.b[j];
                    let want = if gelu { gelu_scalar(y) } else { y };
                    let got = out[c * rows + r];
                    assert!((got - want).abs() < 1e-5, "({r},{c}) {got} vs {want}");
                }
            }
        }
    }
}
