//! Element-wise and row-wise kernels: LayerNorm, erf and GELU, SiLU, exp and softmax, and the lane-wise
//! sums they share.

/// Rows per parallel task of [`layer_norm`].
const NORM_ROWS: usize = 16;

/// Lanes of the explicit reductions ([`sum_lanes`], [`row_moments`], [`dot`], [`softmax`]): sums are
/// formed in this many interleaved partial sums, then added in a fixed order, so that they vectorise
/// and give the same bits on every instruction set.
const LANES: usize = 16;

/// LayerNorm of each `width`-wide row of `x` in place: `(x − mean)·(var + eps)^−½·gamma + beta` with
/// [`row_moments`], rows in parallel (`team::for_each`).
pub fn layer_norm(x: &mut [f32], width: usize, gamma: &[f32], beta: &[f32], eps: f32) {
    assert!(gamma.len() == width && beta.len() == width, "LayerNorm of width {width}");
    crate::team::for_each_chunk_mut(x, NORM_ROWS * width, |_, rows| layer_norm_rows(rows, gamma, beta, eps))
}

vectorised_fn! {
    fn layer_norm_rows(x: &mut [f32], gamma: &[f32], beta: &[f32], eps: f32) {
        for row in x.chunks_exact_mut(gamma.len()) {
            let (mean, var) = row_moments(row);
            let inv = 1.0 / (var + eps).sqrt();
            for ((v, g), b) in row.iter_mut().zip(gamma).zip(beta) {
                *v = (*v - mean) * inv * g + b;
            }
        }
    }
}

/// Mean and (biased) variance of `row`, two-pass, each sum in [`sum_lanes`]'s order.
#[inline(always)]
pub fn row_moments(row: &[f32]) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = sum_lanes(row, |v| v) / n;
    let var = sum_lanes(row, |v| (v - mean) * (v - mean)) / n;
    (mean, var)
}

/// `Σ term(x[i])`: element i added to partial sum i mod [`LANES`], the partial sums then added
/// pairwise in a fixed order.
#[inline(always)]
pub fn sum_lanes(x: &[f32], term: impl Fn(f32) -> f32) -> f32 {
    let mut lanes = [0.0f32; LANES];
    let mut chunks = x.chunks_exact(LANES);
    for chunk in &mut chunks {
        lanes.iter_mut().zip(chunk).for_each(|(l, &v)| *l += term(v));
    }
    lanes.iter_mut().zip(chunks.remainder()).for_each(|(l, &v)| *l += term(v));
    reduce(lanes)
}

/// `Σ a[i]·b[i]` in [`sum_lanes`]'s order (products rounded, not fused), over the shorter length.
#[inline(always)]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; LANES];
    let (mut ca, mut cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    for (x, y) in (&mut ca).zip(&mut cb) {
        lanes.iter_mut().zip(x.iter().zip(y)).for_each(|(l, (x, y))| *l += x * y);
    }
    let rest = ca.remainder().iter().zip(cb.remainder());
    lanes.iter_mut().zip(rest).for_each(|(l, (x, y))| *l += x * y);
    reduce(lanes)
}

/// The partial sums added pairwise: lanes i and i + 8, then i and i + 4, …
#[inline(always)]
fn reduce(mut lanes: [f32; LANES]) -> f32 {
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        let (low, high) = lanes.split_at_mut(width);
        low.iter_mut().zip(&*high).for_each(|(l, h)| *l += h);
    }
    lanes[0]
}

/// erf for f32: the rational approximation of Eigen (`generic_fast_erf_float`), exact to a few ulp,
/// branch-free so that it vectorises.
#[inline(always)]
pub fn erf(x: f32) -> f32 {
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let mut p = -2.726_142_3e-10_f32;
    for c in
        [2.770_681_4e-08, -2.101_024e-06, -5.692_506_4e-05, -7.349_906_3e-04, -2.954_6e-3, -1.609_603_3e-02]
    {
        p = p * x2 + c;
    }
    let mut q = -1.456_607_2e-05_f32;
    for c in [-2.133_740_6e-04, -1.682_827e-03, -7.373_329_2e-03, -1.426_474e-02] {
        q = q * x2 + c;
    }
    x * p / q
}

/// Exact (erf) GELU: `x·(1 + erf(x/√2))/2`.
#[inline(always)]
pub fn gelu_scalar(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

/// [`gelu_scalar`] in place, in parallel blocks (`team::for_each`).
pub fn gelu(x: &mut [f32]) {
    crate::team::for_each_chunk_mut(x, 1 << 14, |_, block| gelu_block(block))
}

vectorised_fn! {
    fn gelu_block(x: &mut [f32]) {
        x.iter_mut().for_each(|v| *v = gelu_scalar(*v))
    }
}

/// SiLU in place: `x·σ(x)`.
pub fn silu(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v /= 1.0 + (-*v).exp();
    }
}

/// e^x for x ≤ 0 (Cephes `expf`: a degree-5 polynomial on x − n·ln 2, times 2^n), within 2 ulp of
/// `f32::exp`, and exactly 0 below −87.3 where e^x is no longer a normal f32. Branch-free and free of
/// library calls, so that loops over it vectorise.
#[inline(always)]
pub fn exp_nonpositive(x: f32) -> f32 {
    // Adding and subtracting 1.5·2²³ rounds to the nearest integer (|v| < 2²²), without `floorf`.
    const ROUND: f32 = 12_582_912.0;
    let xc = if x > -87.3 { x } else { -87.3 };
    let n = (xc * std::f32::consts::LOG2_E + ROUND) - ROUND;
    let r = xc - n * 0.693_359_4 - n * -2.121_944_4e-4;
    let mut p = 1.987_569_1e-4_f32;
    for c in [1.398_199_9e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 5e-1] {
        p = p * r + c;
    }
    let e = (p * r * r + r + 1.0) * f32::from_bits(((n as i32 + 127) as u32) << 23);
    if x < -87.3 {
        0.0
    } else {
        e
    }
}

vectorised_fn! {
    /// Softmax of a row in place: the max, the exponentials through [`exp_nonpositive`], their sum in
    /// [`sum_lanes`]'s order.
    pub fn softmax(row: &mut [f32]) {
        softmax_lanes(row)
    }
}

vectorised_fn! {
    /// [`softmax`] of `row · scale` in place (each product rounded first, as a separate pass would),
    /// in one vectorised pass.
    pub fn softmax_scaled(row: &mut [f32], scale: f32) {
        row.iter_mut().for_each(|v| *v *= scale);
        softmax_lanes(row)
    }
}

/// [`softmax`] for the body of a [`vectorised_fn`].
#[inline(always)]
pub fn softmax_lanes(row: &mut [f32]) {
    let mut lanes = [f32::NEG_INFINITY; LANES];
    for chunk in row.chunks(LANES) {
        lanes.iter_mut().zip(chunk).for_each(|(l, &v)| *l = if v > *l { v } else { *l });
    }
    let max = lanes.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    row.iter_mut().for_each(|v| *v = exp_nonpositive(*v - max));
    let inv = 1.0 / sum_lanes(row, |v| v);
    row.iter_mut().for_each(|v| *v *= inv);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_libm() {
        let mut worst = 0.0f64;
        for i in -6000..=6000 {
            let x = i as f32 * 1e-3;
            worst = worst.max((erf(x) as f64 - libm::erf(x as f64)).abs());
        }
        assert!(worst < 5e-7, "erf max error {worst}");
    }

    #[test]
    fn exp_nonpositive_matches_std() {
        let mut worst = 0.0f32;
        for i in 0..=872_900 {
            let x = -(i as f32) * 1e-4;
            let (got, want) = (exp_nonpositive(x), x.exp());
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 3e-7, "relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        for x in [-87.4, -1e4, -f32::MAX, f32::NEG_INFINITY] {
            assert_eq!(exp_nonpositive(x), 0.0, "e^{x}");
        }
    }

    #[test]
    fn softmax_and_layer_norm() {
        let mut row = [1.0, 2.0, 3.0, -f32::MAX];
        softmax(&mut row);
        let e = [1.0f32, 1f32.exp(), 2f32.exp()];
        let s: f32 = e.iter().sum();
        for i in 0..3 {
            assert!((row[i] - e[i] / s).abs() < 1e-7);
        }
        assert_eq!(row[3], 0.0);
        let mut x = [1.0, 2.0, 3.0, 4.0];
        layer_norm(&mut x, 4, &[2.0; 4], &[1.0; 4], 0.0);
        let inv = 1.0 / 1.25f32.sqrt();
        assert!((x[0] - (1.0 - 1.5 * inv * 2.0)).abs() < 1e-6, "{x:?}");
    }

    #[test]
    fn softmax_scaled_is_scale_then_softmax_bit_for_bit() {
        // 37 elements: whole vectors and a remainder on every path.
        let logits: Vec<f32> = (0..37).map(|i| ((i * 7919) % 101) as f32 * 0.173 - 8.0).collect();
        let scale = 0.125f32.sqrt();
        let mut fused = logits.clone();
        softmax_scaled(&mut fused, scale);
        let mut two_pass: Vec<f32> = logits.iter().map(|v| v * scale).collect();
        softmax(&mut two_pass);
        assert_eq!(
            fused.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            two_pass.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
