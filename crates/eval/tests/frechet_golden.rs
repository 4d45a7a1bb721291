//! Parity with `golden/fgd_frechet.npz` (GENEA's pytorch-fid formula run with scipy; MANIFEST.md §6).

use eval::frechet::{frechet_distance, frechet_distance_of_samples, Gaussian};

const CASES: [(&str, f64); 4] =
    [("case1", 1e-9), ("rankdef", 1e-6), ("n_lt_d", 1e-6), ("synthetic_fallback", 1e-6)];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn golden_frechet_cases() {
    let Some(path) = fileio::fixture("golden/fgd_frechet.npz") else { return };
    let mut npz = fileio::Npz::open(&path).unwrap();
    for (case, rtol) in CASES {
        let expected = npz.array::<f64>(&format!("{case}_fgd")).unwrap().scalar();
        let fallback = npz.array::<bool>(&format!("{case}_eps_fallback_triggered")).unwrap().scalar();
        // The direct-call case names its inputs mu1/mu2/sigma1/sigma2, the others mu_A/mu_B/sigma_A/sigma_B.
        let direct = !npz.contains(&format!("{case}_mu_A"));
        let key = |stat: &str, side: usize| match direct {
            true => format!("{case}_{stat}{}", side + 1),
            false => format!("{case}_{stat}_{}", ["A", "B"][side]),
        };
        let mu_a = npz.array::<f64>(&key("mu", 0)).unwrap().data;
        let mu_b = npz.array::<f64>(&key("mu", 1)).unwrap().data;
        let sigma_a = npz.array::<f64>(&key("sigma", 0)).unwrap().data;
        let sigma_b = npz.array::<f64>(&key("sigma", 1)).unwrap().data;
        let from_stats = frechet_distance(
            &Gaussian::from_parts(mu_a.clone(), &sigma_a).unwrap(),
            &Gaussian::from_parts(mu_b, &sigma_b).unwrap(),
        )
        .unwrap();
        assert!(rel(from_stats.distance, expected) <= rtol, "{case}: {} vs {expected}", from_stats.distance);
        assert_eq!(from_stats.eps_fallback, fallback, "{case}: fallback flag");
        if npz.contains(&format!("{case}_A")) {
            let a = npz.array::<f64>(&format!("{case}_A")).unwrap();
            let b = npz.array::<f64>(&format!("{case}_B")).unwrap();
            let fitted = Gaussian::fit(&a.data, a.rows(), a.row_len()).unwrap();
            let max_mean_err = fitted.mean.iter().zip(&mu_a).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(max_mean_err < 1e-12, "{case}: mean differs by {max_mean_err}");
            let d = a.row_len();
            let max_cov_err =
                (0..d * d).map(|k| (fitted.cov[(k / d, k % d)] - sigma_a[k]).abs()).fold(0.0, f64::max);
            assert!(max_cov_err < 1e-12, "{case}: covariance differs by {max_cov_err}");
            let f = frechet_distance_of_samples(&a.data, a.rows(), &b.data, b.rows(), d).unwrap();
            assert!(rel(f.distance, expected) <= rtol, "{case}: {} vs {expected}", f.distance);
            assert!(!f.eps_fallback, "{case}: fallback must not fire for genuine covariances");
        }
        println!(
            "{case}: {} (golden {expected}, rel {:.2e})",
            from_stats.distance,
            rel(from_stats.distance, expected)
        );
    }
}
