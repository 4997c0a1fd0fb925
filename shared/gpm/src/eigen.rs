//! The projection of the small per-node Hessian blocks of the SQP onto the positive
//! semidefinite cone (docs/prototype-notes.md), by nalgebra's symmetric eigen-decomposition
//! (decision 0025: faster than the cyclic Jacobi it replaced).

use nalgebra::{DMatrix, SymmetricEigen};

/// Replaces the symmetric block `a` (row-major n×n) by V·max(Λ', clip·max|Λ|)·Vᵀ, where Λ'
/// is Λ (negative curvature clipped to a tiny positive value, the positive part kept
/// exactly) or, with `mirror`, |Λ| (curvature kept in directions of negative curvature, so
/// that steps there stay bounded).
pub fn project_psd(a: &mut [f64], n: usize, clip_rel: f64, mirror: bool) {
    let e = SymmetricEigen::new(DMatrix::from_row_slice(n, n, a));
    let lmax = e.eigenvalues.iter().fold(0.0f64, |m, l| m.max(l.abs()));
    if lmax == 0.0 {
        return;
    }
    let floor = clip_rel * lmax;
    if e.eigenvalues.iter().all(|&l| l >= floor) {
        return;
    }
    let lc: Vec<f64> = e
        .eigenvalues
        .iter()
        .map(|&l| if mirror { l.abs() } else { l }.max(floor))
        .collect();
    let v = &e.eigenvectors;
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = (0..n).map(|k| v[(i, k)] * lc[k] * v[(j, k)]).sum();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eigenvalues(a: &[f64], n: usize) -> Vec<f64> {
        SymmetricEigen::new(DMatrix::from_row_slice(n, n, a))
            .eigenvalues
            .iter()
            .copied()
            .collect()
    }

    #[test]
    fn clips_or_mirrors_negative_curvature_and_keeps_the_rest() {
        let n = 4;
        let a = vec![
            2.0, 1.0, 0.0, 0.5, 1.0, -3.0, 0.2, 0.0, 0.0, 0.2, 1.0, 0.0, 0.5, 0.0, 0.0, 0.0,
        ];
        let mut lam = eigenvalues(&a, n);
        lam.sort_by(f64::total_cmp);
        for mirror in [false, true] {
            let mut b = a.clone();
            project_psd(&mut b, n, 1e-8, mirror);
            let mut lb = eigenvalues(&b, n);
            lb.sort_by(f64::total_cmp);
            assert!(lb.iter().all(|&l| l > 0.0), "{lb:?}");
            // Symmetric, and the positive eigenvalues survive exactly.
            for i in 0..n {
                for j in 0..n {
                    assert!((b[i * n + j] - b[j * n + i]).abs() < 1e-13);
                }
            }
            for l in lam.iter().filter(|l| **l > 1e-6) {
                assert!(lb.iter().any(|x| (x - l).abs() < 1e-12), "{l} lost: {lb:?}");
            }
            // Mirrored: |λ| of the negative ones; clipped: tiny.
            let neg = lam[0];
            assert!(neg < 0.0);
            if mirror {
                assert!(lb.iter().any(|x| (x + neg).abs() < 1e-12));
            } else {
                assert!(lb[0] < 1e-6);
            }
        }
        // A PSD block is left as it is.
        let mut c = vec![2.0, 0.5, 0.5, 1.0];
        project_psd(&mut c, 2, 1e-8, false);
        assert_eq!(c, vec![2.0, 0.5, 0.5, 1.0]);
    }
}
