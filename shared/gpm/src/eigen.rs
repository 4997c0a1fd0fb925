//! Symmetric eigen-decomposition of the small per-node Hessian blocks (cyclic Jacobi, Golub &
//! Van Loan §8.5) and their projection onto the positive semidefinite cone (docs/prototype-notes.md).

/// Eigenvalues and eigenvectors (columns of `v`, row-major n×n) of a symmetric matrix.
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm == 0.0 {
        return (vec![0.0; n], v);
    }
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[p * n + q] * a[p * n + q];
            }
        }
        if off.sqrt() <= 1e-15 * norm {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let app = a[p * n + p];
                let aqq = a[q * n + q];
                // Rotation angle that zeroes a[p][q], in the stable tangent form.
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// Replaces the symmetric block `a` (row-major n×n) by V·max(Λ, clip·max|Λ|)·Vᵀ: negative
/// curvature is clipped to a tiny positive value while the positive part is kept exactly.
pub fn clip_to_psd(a: &mut [f64], n: usize, clip_rel: f64) {
    project_psd(a, n, clip_rel, false)
}

/// As [`clip_to_psd`], or with `mirror` negative eigenvalues replaced by their magnitude
/// (keeps curvature in directions of negative curvature: steps there stay bounded).
pub fn project_psd(a: &mut [f64], n: usize, clip_rel: f64, mirror: bool) {
    let (lam, v) = symmetric_eigen(a, n);
    let lmax = lam.iter().fold(0.0f64, |m, l| m.max(l.abs()));
    if lmax == 0.0 {
        return;
    }
    let floor = clip_rel * lmax;
    if lam.iter().all(|&l| l >= floor) {
        return;
    }
    let lc: Vec<f64> = lam
        .iter()
        .map(|&l| if mirror { l.abs() } else { l }.max(floor))
        .collect();
    for i in 0..n {
        for j in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += v[i * n + k] * lc[k] * v[j * n + k];
            }
            a[i * n + j] = s;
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
