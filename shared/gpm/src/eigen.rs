//! The projection of the small per-node Hessian blocks of the SQP onto the positive
//! semidefinite cone (docs/prototype-notes.md), by nalgebra's symmetric eigen-decomposition
//! (decision 0025: faster than the cyclic Jacobi it replaced).

use nalgebra::{DMatrix, SymmetricEigen};

/// Eigenvalues and eigenvectors (columns of `v`, row-major n×n) of a symmetric matrix.
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let e = SymmetricEigen::new(DMatrix::from_row_slice(n, n, a));
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            v[i * n + k] = e.eigenvectors[(i, k)];
        }
    }
    (e.eigenvalues.iter().copied().collect(), v)
}

/// Replaces the symmetric block `a` (row-major n×n) by V·max(Λ, clip·max|Λ|)·Vᵀ: negative
/// curvature is clipped to a tiny positive value while the positive part is kept exactly.
pub fn clip_to_psd(a: &mut [f64], n: usize, clip_rel: f64) {
    project_psd(a, n, clip_rel, false)
}

/// As [`clip_to_psd`], or with `mirror` negative eigenvalues replaced by their magnitude
/// (keeps curvature in directions of negative curvature: steps there stay bounded).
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

    #[test]
    fn reconstructs_and_clips() {
        let n = 4;
        let a = vec![
            2.0, 1.0, 0.0, 0.5, 1.0, -3.0, 0.2, 0.0, 0.0, 0.2, 1.0, 0.0, 0.5, 0.0, 0.0, 0.0,
        ];
        let (lam, v) = symmetric_eigen(&a, n);
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n).map(|k| v[i * n + k] * lam[k] * v[j * n + k]).sum();
                assert!((s - a[i * n + j]).abs() < 1e-13);
            }
        }
        let mut b = a.clone();
        clip_to_psd(&mut b, n, 1e-8);
        let (lb, _) = symmetric_eigen(&b, n);
        assert!(lb.iter().all(|&l| l > 0.0));
        // The positive part survives.
        let lmax_a = lam.iter().cloned().fold(f64::MIN, f64::max);
        let lmax_b = lb.iter().cloned().fold(f64::MIN, f64::max);
        assert!((lmax_a - lmax_b).abs() < 1e-12);
    }
}
