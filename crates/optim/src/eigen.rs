//! Eigendecomposition of a small symmetric matrix by cyclic Jacobi rotations.
//!
//! CMA-ES needs `C = B diag(d) B^T` for sampling and for `C^{-1/2}`. The matrices are small
//! (the dimension of the design space) and decomposed only every few generations, so the simple,
//! robust O(n^3)-per-sweep Jacobi method is enough; it also gives small eigenvalues to good
//! relative accuracy, which matters for ill-conditioned covariance matrices.

/// Sweeps after which the iteration gives up; Jacobi converges quadratically, typically in 6-10.
const MAX_SWEEPS: usize = 64;

/// Eigenvalues and eigenvectors of the symmetric `n x n` matrix `matrix` (row-major; only its
/// symmetric part is meaningful). Returns `(values, vectors)` with `vectors` row-major and the
/// eigenvectors in its columns: `vectors[i * n + k]` is component `i` of eigenvector `k`, whose
/// eigenvalue is `values[k]`. The values are not sorted.
pub(crate) fn symmetric_eigen(matrix: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    assert_eq!(matrix.len(), n * n, "symmetric_eigen: matrix is not n x n");
    let mut a = matrix.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _ in 0..MAX_SWEEPS {
        let mut off_diagonal = 0.0;
        let mut diagonal = 0.0;
        for p in 0..n {
            diagonal += a[p * n + p] * a[p * n + p];
            for q in p + 1..n {
                off_diagonal += a[p * n + q] * a[p * n + q];
            }
        }
        // Converged once the off-diagonal part is at rounding level of the diagonal.
        if off_diagonal <= 1e-32 * diagonal || off_diagonal == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                // Rotation angle phi with cot(2 phi) = theta zeroes a[p][q]; t = tan(phi), the
                // smaller root, keeps the rotation below 45 degrees (stable).
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A <- J^T A J and V <- V J, J the rotation in the (p, q) plane.
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let values = (0..n).map(|k| a[k * n + k]).collect();
    (values, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// max |A v_k - lambda_k v_k| and max |V^T V - I|.
    fn residuals(matrix: &[f64], n: usize) -> (f64, f64) {
        let (values, vectors) = symmetric_eigen(matrix, n);
        let mut eigen_residual: f64 = 0.0;
        let mut orthogonality: f64 = 0.0;
        for k in 0..n {
            for i in 0..n {
                let av: f64 = (0..n).map(|j| matrix[i * n + j] * vectors[j * n + k]).sum();
                eigen_residual = eigen_residual.max((av - values[k] * vectors[i * n + k]).abs());
            }
            for l in 0..n {
                let dot: f64 = (0..n).map(|i| vectors[i * n + k] * vectors[i * n + l]).sum();
                let expected = if k == l { 1.0 } else { 0.0 };
                orthogonality = orthogonality.max((dot - expected).abs());
            }
        }
        (eigen_residual, orthogonality)
    }

    #[test]
    fn two_by_two_by_hand() {
        let (mut values, _) = symmetric_eigen(&[2.0, 1.0, 1.0, 2.0], 2);
        values.sort_by(f64::total_cmp);
        assert!((values[0] - 1.0).abs() < 1e-14 && (values[1] - 3.0).abs() < 1e-14, "{values:?}");
    }

    #[test]
    fn random_symmetric_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for n in [1, 2, 3, 7, 20, 40] {
            let mut m = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..=i {
                    let x: f64 = rng.random_range(-1.0..1.0);
                    m[i * n + j] = x;
                    m[j * n + i] = x;
                }
            }
            let (eigen_residual, orthogonality) = residuals(&m, n);
            assert!(eigen_residual < 1e-12 && orthogonality < 1e-12, "n = {n}: {eigen_residual}, {orthogonality}");
        }
    }

    #[test]
    fn ill_conditioned_matrix_keeps_small_eigenvalues() {
        // Q diag(1e-12 .. 1) Q^T with a fixed rotation Q: the small eigenvalues must survive.
        let n = 6;
        let (_, q) = symmetric_eigen(
            &(0..n * n)
                .map(|k| ((k / n + k % n) as f64).sin() + if k / n == k % n { 3.0 } else { 0.0 })
                .collect::<Vec<_>>(),
            n,
        );
        let d: Vec<f64> = (0..n).map(|i| 10f64.powf(-12.0 * i as f64 / (n - 1) as f64)).collect();
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = (0..n).map(|k| q[i * n + k] * d[k] * q[j * n + k]).sum();
            }
        }
        let (mut values, _) = symmetric_eigen(&m, n);
        values.sort_by(f64::total_cmp);
        let mut expected = d.clone();
        expected.sort_by(f64::total_cmp);
        for (got, want) in values.iter().zip(&expected) {
            assert!((got - want).abs() < 1e-15, "{values:?} vs {expected:?}");
        }
    }
}
