//! Building blocks of the forward tape and the backward pass: Linear gradients through strided products,
//! LayerNorm with its saved statistics, and the derivatives of GELU and SiLU.
//!
//! Matrices are row-major `rows × width` slices unless a [`Mat`] view says otherwise. Every reduction runs
//! in a fixed order, so that results do not depend on the number of threads.

use model::kernels::{erf, matmul, row_moments, vectorised_fn, Mat, MatMut};
use model::{LayerNorm, Linear};

/// Grows `v` to at least `n` elements and returns its first `n`.
pub fn grow(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if v.len() < n {
        v.resize(n, 0.0);
    }
    &mut v[..n]
}

/// The transpose of a view (free: strides swap).
pub fn transpose(m: Mat<'_>) -> Mat<'_> {
    Mat { data: m.data, rows: m.cols, cols: m.rows, rs: m.cs, cs: m.rs }
}

/// `Wᵀ` of a Linear as a `[d_out, d_in]` view.
pub fn w_t(l: &Linear) -> Mat<'_> {
    Mat { data: &l.w, rows: l.d_out, cols: l.d_in, rs: 1, cs: l.ld }
}

/// Gradient of `y = x·W + b` with respect to the parameters: `dW += xᵀ·dy`, `db += Σ_rows dy`.
pub fn linear_grad(x: Mat<'_>, dy: Mat<'_>, grad: &mut Linear) {
    let (d_in, d_out, ld) = (grad.d_in, grad.d_out, grad.ld);
    matmul(MatMut::rows(&mut grad.w, d_in, d_out, ld), transpose(x), dy, true);
    add_column_sums(&mut grad.b, dy);
}

/// Gradient of `y = x·W + b` with respect to `x`: `dx = dy·Wᵀ`, added to `dx` when `accumulate`.
pub fn linear_back(lin: &Linear, dy: Mat<'_>, dx: MatMut<'_>, accumulate: bool) {
    matmul(dx, dy, w_t(lin), accumulate);
}

/// Parallel tasks of a column sum, each a block of whole 16-column groups summed over every row in row
/// order (so the result does not depend on the thread count). Few wide blocks read long runs of each row;
/// blocks of 32 columns read 128 bytes of each row of a 2848 × 1141 gradient, rows 4.5 KiB apart, and cost
/// 6 % of a training step of the demo's network.
const SUM_TASKS: usize = 4;

/// Columns per block of a column sum of `cols` columns (see [`SUM_TASKS`]).
fn sum_block(cols: usize) -> usize {
    cols.div_ceil(SUM_TASKS).next_multiple_of(16).max(16)
}

/// `sums[c] += Σ_r m[r, c]`, rows in order, in parallel blocks of columns.
pub fn add_column_sums(sums: &mut [f32], m: Mat<'_>) {
    let block = sum_block(sums.len());
    model::team::for_each_chunk_mut(sums, block, |i, sums| {
        let (first, cols) = (i * block, sums.len());
        for r in 0..m.rows {
            let row = r * m.rs + first * m.cs;
            if m.cs == 1 {
                sums.iter_mut().zip(&m.data[row..row + cols]).for_each(|(s, v)| *s += v);
            } else {
                sums.iter_mut().enumerate().for_each(|(c, s)| *s += m.data[row + c * m.cs]);
            }
        }
    })
}

/// Rows of a LayerNorm per parallel task.
const NORM_ROWS: usize = 64;

/// LayerNorm of each `width`-wide row of `x` into `out`, saving `x̂ = (x − mean)·rstd` and `rstd` for the
/// backward pass, in parallel blocks of rows. Same arithmetic, in the same order, as `kernels::layer_norm`.
pub fn layer_norm_saved(
    x: &[f32],
    width: usize,
    norm: &LayerNorm,
    eps: f32,
    xhat: &mut [f32],
    rstd: &mut [f32],
    out: &mut [f32],
) {
    let block = NORM_ROWS * width;
    let mut blocks: Vec<_> = x
        .chunks(block)
        .zip(xhat.chunks_mut(block))
        .zip(out.chunks_mut(block))
        .zip(rstd.chunks_mut(NORM_ROWS))
        .collect();
    model::team::for_each_mut(&mut blocks, |_, (((x, xhat), out), rstd)| {
        let rows = x.chunks_exact(width).zip(xhat.chunks_exact_mut(width)).zip(out.chunks_exact_mut(width));
        for (((row, xh), o), r) in rows.zip(rstd.iter_mut()) {
            let (mean, var) = row_moments(row);
            let inv = 1.0 / (var + eps).sqrt();
            *r = inv;
            for ((((v, xh), o), g), b) in
                row.iter().zip(xh.iter_mut()).zip(o.iter_mut()).zip(&norm.gamma).zip(&norm.beta)
            {
                *xh = (*v - mean) * inv;
                *o = *xh * g + b;
            }
        }
    });
}

/// Backward of [`layer_norm_saved`]: `dx = rstd·(dx̂ − mean(dx̂) − x̂·mean(dx̂·x̂))` with `dx̂ = dy·γ` (rows
/// in parallel blocks; the means accumulated in f64), and `dγ += Σ dy·x̂`, `dβ += Σ dy` (columns in
/// parallel blocks, each summed over the rows in order).
pub fn layer_norm_back(
    dy: &[f32],
    xhat: &[f32],
    rstd: &[f32],
    norm: &LayerNorm,
    grad: &mut LayerNorm,
    dx: &mut [f32],
) {
    let width = norm.gamma.len();
    let block = NORM_ROWS * width;
    let mut blocks: Vec<_> = dy
        .chunks(block)
        .zip(xhat.chunks(block))
        .zip(dx.chunks_mut(block))
        .zip(rstd.chunks(NORM_ROWS))
        .collect();
    model::team::for_each_mut(&mut blocks, |_, (((dy, xh), dx), rstd)| {
        let rows = dy.chunks_exact(width).zip(xh.chunks_exact(width)).zip(dx.chunks_exact_mut(width));
        for (((dy, xh), dx), &r) in rows.zip(*rstd) {
            let (mut mean_d, mut mean_dx) = (0.0f64, 0.0f64);
            for ((&g, &y), &x) in norm.gamma.iter().zip(dy).zip(xh) {
                let dxh = (y * g) as f64;
                mean_d += dxh;
                mean_dx += dxh * x as f64;
            }
            let (mean_d, mean_dx) = ((mean_d / width as f64) as f32, (mean_dx / width as f64) as f32);
            for (((&y, &x), d), &g) in dy.iter().zip(xh).zip(dx.iter_mut()).zip(&norm.gamma) {
                *d = r * (y * g - mean_d - x * mean_dx);
            }
        }
    });
    let block = sum_block(width);
    let mut columns: Vec<_> = grad.gamma.chunks_mut(block).zip(grad.beta.chunks_mut(block)).collect();
    model::team::for_each_mut(&mut columns, |i, (gamma, beta)| {
        let first = i * block;
        for (dy, xh) in dy.chunks_exact(width).zip(xhat.chunks_exact(width)) {
            let (dy, xh) = (&dy[first..first + gamma.len()], &xh[first..first + gamma.len()]);
            for (((g, b), &y), &x) in gamma.iter_mut().zip(beta.iter_mut()).zip(dy).zip(xh) {
                *g += y * x;
                *b += y;
            }
        }
    });
}

/// `d *= GELU'(x)` element-wise for the exact (erf) GELU: `Φ(x) + x·φ(x)`, in parallel blocks
/// (`team::for_each`).
pub fn gelu_back(x: &[f32], d: &mut [f32]) {
    const BLOCK: usize = 1 << 14;
    model::team::for_each_chunk_mut(d, BLOCK, |i, d| {
        let x = &x[i * BLOCK..][..d.len()];
        // The density's e^(−x²/2) through libm in a loop of its own, so that the rest (erf above all)
        // runs in vectors; the library call kept a single loop scalar.
        let mut density = [0.0f32; 256];
        for (d, x) in d.chunks_mut(density.len()).zip(x.chunks(density.len())) {
            let density = &mut density[..d.len()];
            density.iter_mut().zip(x).for_each(|(e, &x)| *e = (-0.5 * x * x).exp());
            gelu_back_with(x, density, d);
        }
    })
}

vectorised_fn! {
    /// `d *= Φ(x) + x·φ(x)` given `density` = e^(−x²/2).
    fn gelu_back_with(x: &[f32], density: &[f32], d: &mut [f32]) {
        const INV_SQRT_2PI: f32 = 0.398_942_3;
        for ((d, &x), &e) in d.iter_mut().zip(x).zip(density) {
            let cdf = 0.5 * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
            *d *= cdf + x * INV_SQRT_2PI * e;
        }
    }
}

/// `d *= SiLU'(x) = σ(x)·(1 + x·(1 − σ(x)))` element-wise.
pub fn silu_back(x: &[f32], d: &mut [f32]) {
    for (d, &x) in d.iter_mut().zip(x) {
        let s = 1.0 / (1.0 + (-x).exp());
        *d *= s * (1.0 + x * (1.0 - s));
    }
}

/// `sum = x + y·W + b`, the residual branch before a LayerNorm, in `model`'s order of operations.
pub fn residual(sum: &mut [f32], x: &[f32], lin: &Linear, y: &[f32]) {
    let rows = x.len() / lin.d_out;
    sum.copy_from_slice(x);
    lin.apply_add(Mat::rows(y, rows, lin.d_in, lin.d_in), MatMut::rows(sum, rows, lin.d_out, lin.d_out));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activation_derivatives_match_differences() {
        for i in -40..=40 {
            let x = i as f32 * 0.1;
            let h = 1e-2f64;
            let gelu = |x: f64| 0.5 * x * (1.0 + erf((x / std::f64::consts::SQRT_2) as f32) as f64);
            let silu = |x: f64| x / (1.0 + (-x).exp());
            for (f, back) in
                [(&gelu as &dyn Fn(f64) -> f64, gelu_back as fn(&[f32], &mut [f32])), (&silu, silu_back)]
            {
                let want = (f(x as f64 + h) - f(x as f64 - h)) / (2.0 * h);
                let mut d = [1.0f32];
                back(&[x], &mut d);
                assert!((d[0] as f64 - want).abs() < 1e-3, "x {x}: {} vs {want}", d[0]);
            }
        }
    }

    #[test]
    fn column_sums_in_blocks_equal_row_order_sums() {
        let (rows, cols) = (5, 70);
        let m: Vec<f32> = (0..rows * cols).map(|i| ((i * 37) % 101) as f32 * 0.013 - 0.6).collect();
        let want: Vec<f32> = (0..cols).map(|c| (0..rows).fold(1.0, |s, r| s + m[r * cols + c])).collect();
        // The same matrix stored column by column: a view with a column stride.
        let by_columns: Vec<f32> = (0..cols * rows).map(|i| m[(i % rows) * cols + i / rows]).collect();
        let strided = Mat { data: &by_columns, rows, cols, rs: 1, cs: rows };
        for view in [Mat::rows(&m, rows, cols, cols), strided] {
            let mut sums = vec![1.0; cols];
            model::team::run(2, || add_column_sums(&mut sums, view));
            assert_eq!(sums, want);
        }
    }

    #[test]
    fn column_sums_and_linear_grad() {
        let x = [1.0, 2.0, 3.0, 4.0]; // 2×2
        let dy = [1.0, 0.0, -1.0, 0.5, 2.0, 1.0]; // 2×3
        let mut g = Linear { d_in: 2, d_out: 3, ld: 4, w: vec![0.0; 8], b: vec![0.0; 3], panels: None };
        linear_grad(Mat::rows(&x, 2, 2, 2), Mat::rows(&dy, 2, 3, 3), &mut g);
        // dW[i][o] = Σ_r x[r][i]·dy[r][o]
        assert_eq!(&g.w[..3], &[1.0 + 3.0 * 0.5, 3.0 * 2.0, -1.0 + 3.0]);
        assert_eq!(&g.w[4..7], &[2.0 + 4.0 * 0.5, 4.0 * 2.0, -2.0 + 4.0]);
        assert_eq!(g.w[3], 0.0, "padding untouched");
        assert_eq!(g.b, vec![1.5, 2.0, 0.0]);
    }
}
