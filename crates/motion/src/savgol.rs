//! Savitzky-Golay smoothing, as `scipy.signal.savgol_filter(x, window, order, mode='interp')`.
//!
//! Interior samples are the least-squares polynomial of degree `order` through the `window` samples
//! centred on them, evaluated at the centre. In `interp` mode the first and last `window / 2` samples
//! take the values of the polynomial fitted to the first (last) `window` samples. The fit is computed as
//! a projection on an orthonormal polynomial basis over centred abscissae, which is exact to a few ulps.
//!
//! scipy refuses inputs shorter than the window; [`fitting_window`] picks the largest odd window that fits
//! instead (none below 3 samples, and never one that would not leave a smoothing polynomial).

/// The `window × window` hat matrix of a polynomial least-squares fit: row `i` holds the weights giving
/// the fitted value at sample `i` of the window from the window's samples. `order < window`, `window` ≥ 1.
fn hat_matrix(window: usize, order: usize) -> Vec<Vec<f64>> {
    let centre = (window as f64 - 1.0) / 2.0;
    // Columns 1, t, t², … over the centred abscissae, orthonormalised (modified Gram-Schmidt, twice).
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(order + 1);
    for degree in 0..=order {
        let mut column: Vec<f64> = (0..window).map(|i| (i as f64 - centre).powi(degree as i32)).collect();
        for _ in 0..2 {
            for q in &basis {
                let dot: f64 = q.iter().zip(&column).map(|(a, b)| a * b).sum();
                column.iter_mut().zip(q).for_each(|(c, q)| *c -= dot * q);
            }
        }
        let norm = column.iter().map(|c| c * c).sum::<f64>().sqrt();
        column.iter_mut().for_each(|c| *c /= norm);
        basis.push(column);
    }
    (0..window).map(|i| (0..window).map(|j| basis.iter().map(|q| q[i] * q[j]).sum()).collect()).collect()
}

/// The central (convolution) coefficients, as `scipy.signal.savgol_coeffs(window, order)`; `window` odd.
pub fn central_coefficients(window: usize, order: usize) -> Vec<f64> {
    hat_matrix(window, order).swap_remove(window / 2)
}

/// The window actually used for a sequence of `len` samples when `window` is asked for: `window` itself
/// if it fits, else the largest odd window ≤ `len`; `None` when that would be below 3 or not above
/// `order` (no smoothing possible).
pub fn fitting_window(len: usize, window: usize, order: usize) -> Option<usize> {
    let w = window.min(if len % 2 == 1 { len } else { len.saturating_sub(1) });
    (w >= 3 && w > order).then_some(w)
}

/// Smooths one signal with an odd `window` > `order` that is ≤ `x.len()` (see [`fitting_window`]).
///
/// # Panics
/// If the window is even, not above `order`, or longer than the signal.
pub fn filter(x: &[f64], window: usize, order: usize) -> Vec<f64> {
    Filter::new(window, order).apply(x)
}

/// A Savitzky-Golay filter with its weights precomputed, for filtering many columns.
#[derive(Debug, Clone)]
pub struct Filter {
    window: usize,
    hat: Vec<Vec<f64>>,
}

impl Filter {
    /// # Panics
    /// If `window` is even or not above `order`.
    pub fn new(window: usize, order: usize) -> Self {
        assert!(
            window % 2 == 1 && window > order,
            "Savitzky-Golay window {window} must be odd and > {order}"
        );
        Self { window, hat: hat_matrix(window, order) }
    }

    pub fn window(&self) -> usize {
        self.window
    }

    /// Filters `x` (`mode='interp'`).
    ///
    /// # Panics
    /// If `x` is shorter than the window.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let (w, half, n) = (self.window, self.window / 2, x.len());
        assert!(n >= w, "signal of {n} samples is shorter than the Savitzky-Golay window {w}");
        let dot = |weights: &[f64], samples: &[f64]| weights.iter().zip(samples).map(|(a, b)| a * b).sum();
        let centre = &self.hat[half];
        let mut y: Vec<f64> = vec![0.0; n];
        for i in half..n - half {
            y[i] = dot(centre, &x[i - half..=i + half]);
        }
        for i in 0..half {
            y[i] = dot(&self.hat[i], &x[..w]);
            y[n - half + i] = dot(&self.hat[w - half + i], &x[n - w..]);
        }
        y
    }
}

/// Filters every column of a row-major `rows × cols` matrix in place.
pub fn filter_columns(data: &mut [f64], cols: usize, filter: &Filter) {
    let rows = data.len() / cols;
    let mut column = vec![0.0; rows];
    for c in 0..cols {
        column.iter_mut().enumerate().for_each(|(r, v)| *v = data[r * cols + c]);
        for (r, v) in filter.apply(&column).into_iter().enumerate() {
            data[r * cols + c] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fileio::Npz;

    fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        let worst = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(worst <= tol, "{what}: max |diff| {worst:e} > {tol:e}");
    }

    #[test]
    fn central_coefficients_match_the_closed_form() {
        // Order 2, half-width m: c_k = (3(3m²+3m−1) − 15k²) / ((2m−1)(2m+1)(2m+3)).
        let ours = central_coefficients(15, 2);
        for (i, c) in ours.iter().enumerate() {
            let k = i as f64 - 7.0;
            assert!((c - (501.0 - 15.0 * k * k) / 3315.0).abs() < 1e-16, "coefficient {i}");
        }
    }

    #[test]
    fn quadratics_pass_unchanged_and_short_windows_are_chosen() {
        let x: Vec<f64> = (0..20).map(|i| 0.5 * (i * i) as f64 - 3.0 * i as f64 + 7.0).collect();
        assert_close(&filter(&x, 15, 2), &x, 1e-11, "quadratic");
        assert_eq!(fitting_window(200, 15, 2), Some(15));
        assert_eq!(fitting_window(10, 15, 2), Some(9));
        assert_eq!(fitting_window(3, 15, 2), Some(3));
        assert_eq!(fitting_window(2, 15, 2), None);
        assert_eq!(fitting_window(0, 15, 2), None);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn matches_scipy() {
        let Some(path) = fileio::fixture("golden/savgol_15_2_interp.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let coeffs = npz.array::<f64>("central_coeffs").unwrap();
        assert_close(&central_coefficients(15, 2), &coeffs.data, 1e-15, "central_coeffs");
        let f = Filter::new(15, 2);
        for (input, output) in
            [("x_120x7", "y_120x7"), ("x_120x7", "y_120x7_percolumn_1d"), ("x_15x3", "y_15x3")]
        {
            let x = npz.array::<f64>(input).unwrap();
            let mut y = x.data.clone();
            filter_columns(&mut y, x.shape[1], &f);
            assert_close(&y, &npz.array::<f64>(output).unwrap().data, 1e-12, output);
        }
        // f32 input: scipy's interior samples are the f64 sums rounded to f32 (we match them exactly);
        // its polynomial edge fit of f32 input loses about 1e-6 relative (up to 5.7e-6 here), so the
        // edges are checked against our exact f64 fit at 1e-5 relative instead of the manifest's 1e-6.
        let x32 = npz.array::<f64>("x_120x7_f32").unwrap();
        let mut y = x32.data.clone();
        filter_columns(&mut y, 7, &f);
        let golden = npz.array::<f64>("y_120x7_f32").unwrap().data;
        for (i, (ours, theirs)) in y.iter().zip(&golden).enumerate() {
            let row = i / 7;
            if (7..113).contains(&row) {
                assert_eq!(*ours as f32 as f64, *theirs, "interior sample {i}");
            } else {
                assert!(
                    (ours - theirs).abs() <= 1e-5 * theirs.abs().max(1.0),
                    "edge sample {i}: {ours} vs {theirs}"
                );
            }
        }
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn shorter_than_the_window_uses_the_largest_odd_window() {
        // scipy raises for (10,3) with window 15 (golden meta); we smooth with window 9 instead.
        let Some(path) = fileio::fixture("golden/savgol_15_2_interp.npz") else { return };
        let x = Npz::open(&path).unwrap().array::<f64>("x_10x3").unwrap();
        let window = fitting_window(x.rows(), 15, 2).unwrap();
        assert_eq!(window, 9);
        let mut y = x.data.clone();
        filter_columns(&mut y, 3, &Filter::new(window, 2));
        let column0: Vec<f64> = (0..10).map(|r| x.data[r * 3]).collect();
        let expected = filter(&column0, 9, 2);
        assert_close(&(0..10).map(|r| y[r * 3]).collect::<Vec<_>>(), &expected, 0.0, "column 0");
        assert!(y.iter().zip(&x.data).any(|(a, b)| (a - b).abs() > 1e-6), "window 9 must smooth");
    }
}
