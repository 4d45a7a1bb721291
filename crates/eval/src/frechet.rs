//! The Fréchet distance between two Gaussians fitted to feature sets (FGD; EVALUATION.md §1.2).
//!
//! `d² = ‖μ₁ − μ₂‖² + tr Σ₁ + tr Σ₂ − 2 tr √(Σ₁Σ₂)`, with μ the sample mean and Σ the sample covariance
//! (`np.cov(rowvar=False)`, ddof 1) of per-window feature vectors (rows are samples).
//!
//! The trace of the matrix square root is computed without a general complex `sqrtm`: for symmetric
//! positive semi-definite Σ₁, Σ₂ the eigenvalues of Σ₁Σ₂ equal those of the symmetric matrix
//! `√Σ₁ Σ₂ √Σ₁ = (√Σ₂√Σ₁)ᵀ(√Σ₂√Σ₁)`, so `tr √(Σ₁Σ₂) = Σᵢ σᵢ(√Σ₂ √Σ₁)`, the sum of singular values, from two
//! symmetric eigendecompositions (for the square roots) and one SVD in f64. Eigenvalues of Σ below
//! `n·ε·λ_max` are rounding noise of a rank-deficient matrix and are set to 0. Summing singular values
//! rather than square-rooting eigenvalues of the product keeps FGD(X, X) at rounding level (≈1e-12
//! relative) even with fewer samples than dimensions, where √ of near-zero noise eigenvalues would bias
//! the trace by ~√ε each. This is the true Fréchet distance; it
//! differs from scipy's `sqrtm` only by rounding (about 1e-8 relative on rank-deficient covariances,
//! where scipy's result is complex and pytorch-fid takes its real part).
//!
//! Matrices that are not symmetric (not covariances, e.g. a direct call with arbitrary matrices) take the
//! general path: `tr √M = Σᵢ Re √λᵢ(M)` (principal roots) over the complex eigenvalues of `M = Σ₁Σ₂`.
//! There pytorch-fid's fallback is reproduced: scipy's Schur-based `sqrtm` divides by `√λᵢ + √λⱼ`, which
//! is 0 (a non-finite result) when `M` has two eigenvalues that are exactly zero, and the formula then
//! retries with `eps = 1e-6` added to both diagonals. For genuine covariances the product is always
//! diagonalisable with eigenvalues ≥ 0, the fallback never fires (golden MANIFEST §6), and this crate
//! falls back only if an eigendecomposition fails.

use crate::{Error, Result};
use faer::{Mat, Side};

/// pytorch-fid's `eps`: added to both covariance diagonals when the square root is not finite.
pub const FALLBACK_EPS: f64 = 1e-6;

/// Mean and covariance of a feature set.
#[derive(Debug, Clone)]
pub struct Gaussian {
    /// Per-feature mean (length d).
    pub mean: Vec<f64>,
    /// d × d covariance with ddof 1 (`np.cov(X, rowvar=False)`).
    pub cov: Mat<f64>,
}

/// The Fréchet distance and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Frechet {
    /// The squared Fréchet distance (what the field calls FGD), in squared feature units.
    pub distance: f64,
    /// `‖μ₁ − μ₂‖²`.
    pub mean_term: f64,
    /// `tr Σ₁ + tr Σ₂ − 2 tr √(Σ₁Σ₂)`.
    pub cov_term: f64,
    /// Whether the eps fallback was used for the square root.
    pub eps_fallback: bool,
}

impl Gaussian {
    /// Fits mean and covariance to `rows` samples of `dims` features, `samples` row-major (rows × dims).
    /// Needs at least 2 rows and finite values.
    pub fn fit(samples: &[f64], rows: usize, dims: usize) -> Result<Self> {
        if rows < 2 || dims == 0 || samples.len() != rows * dims {
            return Err(Error::input(
                "feature set",
                format!(
                    "expected at least 2 rows of at least 1 feature, got {} values for {rows} × {dims}",
                    samples.len()
                ),
            ));
        }
        if let Some(i) = samples.iter().position(|x| !x.is_finite()) {
            return Err(Error::input(
                "feature set",
                format!("value at row {}, column {} is not finite", i / dims, i % dims),
            ));
        }
        let mut mean = vec![0.0; dims];
        for row in samples.chunks_exact(dims) {
            mean.iter_mut().zip(row).for_each(|(m, x)| *m += x);
        }
        mean.iter_mut().for_each(|m| *m /= rows as f64);
        let centred = Mat::from_fn(rows, dims, |i, j| samples[i * dims + j] - mean[j]);
        let mut cov = centred.transpose() * &centred;
        let scale = 1.0 / (rows as f64 - 1.0);
        for j in 0..dims {
            for i in j..dims {
                let v = cov[(i, j)] * scale;
                cov[(i, j)] = v;
                cov[(j, i)] = v;
            }
        }
        Ok(Self { mean, cov })
    }

    /// A Gaussian from a given mean and covariance (d and d × d row-major).
    pub fn from_parts(mean: Vec<f64>, cov_row_major: &[f64]) -> Result<Self> {
        let d = mean.len();
        if cov_row_major.len() != d * d {
            return Err(Error::input(
                "covariance",
                format!("expected {d} × {d} = {} values, got {}", d * d, cov_row_major.len()),
            ));
        }
        Ok(Self { cov: Mat::from_fn(d, d, |i, j| cov_row_major[i * d + j]), mean })
    }

    pub fn dims(&self) -> usize {
        self.mean.len()
    }
}

/// The Fréchet distance between two feature sets given as row-major `rows × dims` arrays.
pub fn frechet_distance_of_samples(
    a: &[f64],
    rows_a: usize,
    b: &[f64],
    rows_b: usize,
    dims: usize,
) -> Result<Frechet> {
    frechet_distance(&Gaussian::fit(a, rows_a, dims)?, &Gaussian::fit(b, rows_b, dims)?)
}

/// The Fréchet distance between two Gaussians (see the module documentation for the method).
pub fn frechet_distance(a: &Gaussian, b: &Gaussian) -> Result<Frechet> {
    let d = a.dims();
    if b.dims() != d || a.cov.nrows() != d || a.cov.ncols() != d || b.cov.nrows() != d || b.cov.ncols() != d {
        return Err(Error::input(
            "Fréchet distance",
            format!(
                "dimensions differ: mean {} with covariance {}×{}, mean {} with covariance {}×{}",
                d,
                a.cov.nrows(),
                a.cov.ncols(),
                b.dims(),
                b.cov.nrows(),
                b.cov.ncols()
            ),
        ));
    }
    let mean_term: f64 = a.mean.iter().zip(&b.mean).map(|(x, y)| (x - y) * (x - y)).sum();
    let trace = |m: &Mat<f64>| (0..d).map(|i| m[(i, i)]).sum::<f64>();
    let symmetric = is_symmetric(&a.cov) && is_symmetric(&b.cov);
    let root_trace = |s1: &Mat<f64>, s2: &Mat<f64>| {
        if symmetric {
            trace_sqrt_product_symmetric(s1, s2)
        } else {
            trace_sqrt_product_general(s1, s2)
        }
    };
    let (tr_sqrt, eps_fallback) = match root_trace(&a.cov, &b.cov) {
        Some(t) => (t, false),
        None => {
            tracing::warn!(
                "Fréchet distance: singular product; adding {FALLBACK_EPS:e} to the covariance diagonals"
            );
            let offset =
                |m: &Mat<f64>| Mat::from_fn(d, d, |i, j| m[(i, j)] + if i == j { FALLBACK_EPS } else { 0.0 });
            let t = root_trace(&offset(&a.cov), &offset(&b.cov)).ok_or_else(|| {
                Error::Numeric("Fréchet distance: the square root failed even with eps added".into())
            })?;
            (t, true)
        }
    };
    let cov_term = trace(&a.cov) + trace(&b.cov) - 2.0 * tr_sqrt;
    let distance = mean_term + cov_term;
    if !distance.is_finite() {
        return Err(Error::Numeric(format!("Fréchet distance is not finite ({distance})")));
    }
    Ok(Frechet { distance, mean_term, cov_term, eps_fallback })
}

/// Symmetric to within rounding (relative 1e-10 of the largest entry).
fn is_symmetric(m: &Mat<f64>) -> bool {
    let n = m.nrows();
    let scale =
        (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(0.0f64, |s, (i, j)| s.max(m[(i, j)].abs()));
    let tol = 1e-10 * scale;
    (0..n).all(|i| (0..i).all(|j| (m[(i, j)] - m[(j, i)]).abs() <= tol))
}

/// `Σ √λᵢ(√Σ₁ Σ₂ √Σ₁)` for symmetric PSD inputs, computed as the sum of singular values of `√Σ₂ √Σ₁`
/// (`√Σ₁ Σ₂ √Σ₁ = (√Σ₂√Σ₁)ᵀ(√Σ₂√Σ₁)`), which has absolute error about `n·ε·σ_max` instead of the
/// `√(ε·λ_max)` per near-zero eigenvalue that square-rooting eigenvalues of the product would give;
/// `None` if a decomposition fails.
fn trace_sqrt_product_symmetric(s1: &Mat<f64>, s2: &Mat<f64>) -> Option<f64> {
    let product = &symmetric_sqrt(s2)? * &symmetric_sqrt(s1)?;
    let t: f64 = product.singular_values().ok()?.iter().sum();
    t.is_finite().then_some(t)
}

/// `U diag(√λ) Uᵀ` of a symmetric PSD matrix, eigenvalues below `n·ε·max|λ|` (rounding noise) set to 0.
fn symmetric_sqrt(m: &Mat<f64>) -> Option<Mat<f64>> {
    let evd = m.self_adjoint_eigen(Side::Lower).ok()?;
    let (u, s) = (evd.U(), evd.S().column_vector());
    let n = m.nrows();
    let scale = (0..n).fold(0.0f64, |a, i| a.max(s[i].abs()));
    let tol = n as f64 * f64::EPSILON * scale;
    let roots: Vec<f64> = (0..n).map(|i| if s[i] > tol { s[i].sqrt() } else { 0.0 }).collect();
    let u_scaled = Mat::from_fn(n, n, |i, j| u[(i, j)] * roots[j]);
    Some(&u_scaled * u.transpose())
}

/// `Σ Re √λᵢ(Σ₁Σ₂)` over principal roots; `None` where scipy's Schur `sqrtm` is non-finite (two exactly
/// zero eigenvalues) or the eigenvalues cannot be computed.
fn trace_sqrt_product_general(s1: &Mat<f64>, s2: &Mat<f64>) -> Option<f64> {
    let eig = (s1 * s2).eigenvalues().ok()?;
    let exact_zeros = eig.iter().filter(|z| z.re == 0.0 && z.im == 0.0).count();
    if exact_zeros >= 2 {
        return None;
    }
    let t: f64 = eig.iter().map(|z| ((z.re.hypot(z.im) + z.re) * 0.5).max(0.0).sqrt()).sum();
    t.is_finite().then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_sets_give_zero() {
        let x: Vec<f64> = (0..60).map(|i| ((i * 37 % 11) as f64).sin() + i as f64 * 0.01).collect();
        let f = frechet_distance_of_samples(&x, 20, &x, 20, 3).unwrap();
        assert!(f.distance.abs() < 1e-12, "{f:?}");
        assert!(!f.eps_fallback);
    }

    #[test]
    fn one_dimensional_closed_form() {
        // d² = (μ₁−μ₂)² + (σ₁ − σ₂)² in one dimension.
        let a = Gaussian::from_parts(vec![1.0], &[4.0]).unwrap();
        let b = Gaussian::from_parts(vec![-2.0], &[9.0]).unwrap();
        let f = frechet_distance(&a, &b).unwrap();
        assert!((f.distance - (9.0 + 1.0)).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn covariance_uses_ddof_one() {
        let g = Gaussian::fit(&[1.0, 2.0, 3.0, 4.0], 4, 1).unwrap();
        assert_eq!(g.mean, vec![2.5]);
        assert!((g.cov[(0, 0)] - 5.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Gaussian::fit(&[1.0, 2.0], 1, 2).is_err());
        assert!(Gaussian::fit(&[1.0, f64::NAN, 2.0, 3.0], 2, 2).is_err());
        let a = Gaussian::from_parts(vec![0.0], &[1.0]).unwrap();
        let b = Gaussian::from_parts(vec![0.0, 0.0], &[1.0, 0.0, 0.0, 1.0]).unwrap();
        assert!(frechet_distance(&a, &b).is_err());
    }
}
