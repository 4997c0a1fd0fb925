//! Legendre–Gauss points, quadrature weights, the GPM differentiation matrix and barycentric
//! Lagrange interpolation. Maths: Benson et al. (2006) GPM; nodes by Newton on the
//! three-term Legendre recurrence, interpolation in barycentric form (Berrut & Trefethen 2004).

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre_with_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    // P_n' from (1 − x²) P_n' = n (P_{n−1} − x P_n); LG points are interior so 1 − x² > 0.
    let dp = n as f64 * (p0 - x * p1) / (1.0 - x * x);
    (p1, dp)
}

/// The N Legendre–Gauss points in ascending order and their quadrature weights.
pub fn lg_nodes_weights(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "at least one LG point");
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let nf = n as f64;
    // Roots come in ± pairs; solve for the upper half and mirror, which keeps the
    // symmetry exact and halves the work.
    for i in 0..n.div_ceil(2) {
        // Tricomi-style initial guess, good to O(N^-2); Newton then converges in a few steps.
        let theta = std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5);
        let mut xi = (1.0 - (nf - 1.0) / (8.0 * nf * nf * nf)) * theta.cos();
        for _ in 0..100 {
            let (p, dp) = legendre_with_derivative(n, xi);
            let dx = p / dp;
            xi -= dx;
            if dx.abs() <= 1e-16 * xi.abs().max(1.0) {
                break;
            }
        }
        if n % 2 == 1 && i == n / 2 {
            xi = 0.0;
        }
        let (_, dp) = legendre_with_derivative(n, xi);
        let wi = 2.0 / ((1.0 - xi * xi) * dp * dp);
        x[n - 1 - i] = xi;
        x[i] = -xi;
        w[n - 1 - i] = wi;
        w[i] = wi;
    }
    (x, w)
}

/// Barycentric weights of the support points, scaled by 2 per factor so that they
/// neither under- nor overflow for N up to a few hundred on [−1, 1]; only their ratios matter.
pub fn barycentric_weights(s: &[f64]) -> Vec<f64> {
    (0..s.len())
        .map(|l| {
            let mut p = 1.0;
            for (m, sm) in s.iter().enumerate() {
                if m != l {
                    p *= 2.0 * (s[l] - sm);
                }
            }
            1.0 / p
        })
        .collect()
}

/// One GPM interval on τ ∈ [−1, 1]: the support points τ0 = −1, τ1..τN (LG), the
/// differentiation matrix D (N × (N+1), rows at the LG points) and the Gauss weights.
#[derive(Debug, Clone)]
pub struct LgInterval {
    pub n: usize,
    /// τ0 = −1 followed by the N LG points.
    pub support: Vec<f64>,
    pub weights: Vec<f64>,
    /// Row-major, `d[k * (n + 1) + l]` = L_l'(τ_{k+1}).
    pub d: Vec<f64>,
    pub bary_state: Vec<f64>,
    pub bary_control: Vec<f64>,
    /// L_l(1): the state interpolant's value at τ = 1 from the support values. Because the
    /// N-point Gauss rule integrates the degree-(N−1) derivative of that interpolant exactly,
    /// Σ_k w_k (D X)_k = X(1) − X0; so with the defects satisfied the Gauss-quadrature end
    /// state X0 + Σ_k w_k·(h/2)f_k equals Σ_l end_l X_l, a linear row with N + 1 entries.
    pub end: Vec<f64>,
}

impl LgInterval {
    pub fn new(n: usize) -> LgInterval {
        let (x, w) = lg_nodes_weights(n);
        let mut support = Vec::with_capacity(n + 1);
        support.push(-1.0);
        support.extend_from_slice(&x);
        let b = barycentric_weights(&support);
        let mut d = vec![0.0; n * (n + 1)];
        for k in 1..=n {
            let mut diag = 0.0;
            for l in 0..=n {
                if l != k {
                    let v = (b[l] / b[k]) / (support[k] - support[l]);
                    d[(k - 1) * (n + 1) + l] = v;
                    diag -= v;
                }
            }
            // The negative-sum diagonal makes D annihilate constants to rounding.
            d[(k - 1) * (n + 1) + k] = diag;
        }
        let bary_control = barycentric_weights(&x);
        let end = basis(&support, &b, 1.0);
        LgInterval {
            n,
            support,
            weights: w,
            d,
            bary_state: b,
            bary_control,
            end,
        }
    }

    /// D entry for LG row k (1..=N) and support column l (0..=N).
    #[inline]
    pub fn d(&self, k: usize, l: usize) -> f64 {
        self.d[(k - 1) * (self.n + 1) + l]
    }

    /// Lagrange basis values at τ for the state support (τ0..τN).
    pub fn state_basis(&self, tau: f64) -> Vec<f64> {
        basis(&self.support, &self.bary_state, tau)
    }

    /// Lagrange basis values at τ for the control support (τ1..τN).
    pub fn control_basis(&self, tau: f64) -> Vec<f64> {
        basis(&self.support[1..], &self.bary_control, tau)
    }
}

/// Values of the Lagrange basis polynomials at τ, by the barycentric formula.
pub fn basis(s: &[f64], b: &[f64], tau: f64) -> Vec<f64> {
    let mut out = vec![0.0; s.len()];
    if let Some(j) = s.iter().position(|&sj| sj == tau) {
        out[j] = 1.0;
        return out;
    }
    let mut sum = 0.0;
    for j in 0..s.len() {
        out[j] = b[j] / (tau - s[j]);
        sum += out[j];
    }
    for o in &mut out {
        *o /= sum;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_nodes_and_weights() {
        let (x, w) = lg_nodes_weights(3);
        let r = (0.6f64).sqrt();
        assert!((x[0] + r).abs() < 1e-15 && x[1].abs() < 1e-15 && (x[2] - r).abs() < 1e-15);
        assert!((w[0] - 5.0 / 9.0).abs() < 1e-15 && (w[1] - 8.0 / 9.0).abs() < 1e-15);
        let (x, w) = lg_nodes_weights(5);
        // Abramowitz & Stegun table 25.4.
        assert!((x[4] - 0.906_179_845_938_664).abs() < 1e-14);
        assert!((x[3] - 0.538_469_310_105_683).abs() < 1e-14);
        assert!((w[4] - 0.236_926_885_056_189).abs() < 1e-14);
        assert!((w[3] - 0.478_628_670_499_366).abs() < 1e-14);
        assert!((w[2] - 0.568_888_888_888_889).abs() < 1e-14);
    }

    #[test]
    fn weights_sum_and_exactness_up_to_150() {
        for n in [1usize, 2, 7, 8, 10, 31, 64, 100, 150] {
            let (x, w) = lg_nodes_weights(n);
            let s: f64 = w.iter().sum();
            assert!((s - 2.0).abs() < 1e-13, "n={n} Σw={s}");
            for i in 1..n {
                assert!(x[i] > x[i - 1]);
            }
            // ∫ τ^p over [−1, 1] is exact for p ≤ 2N−1.
            for p in [2 * n - 2, 2 * n - 1] {
                let q: f64 = x
                    .iter()
                    .zip(&w)
                    .map(|(xi, wi)| wi * xi.powi(p as i32))
                    .sum();
                let exact = if p % 2 == 1 {
                    0.0
                } else {
                    2.0 / (p as f64 + 1.0)
                };
                assert!((q - exact).abs() < 1e-14, "n={n} p={p} {q} vs {exact}");
            }
            // Each node is a root of P_N to machine precision.
            for &xi in &x {
                let (p, dp) = legendre_with_derivative(n, xi);
                assert!((p / dp).abs() < 1e-14, "n={n}");
            }
        }
    }

    #[test]
    fn differentiation_matrix_exact_for_degree_n() {
        for n in [1usize, 3, 8, 20, 40] {
            let iv = LgInterval::new(n);
            for p in [0usize, 1, n] {
                for k in 1..=n {
                    let dp: f64 = (0..=n)
                        .map(|l| iv.d(k, l) * iv.support[l].powi(p as i32))
                        .sum();
                    let exact = if p == 0 {
                        0.0
                    } else {
                        p as f64 * iv.support[k].powi(p as i32 - 1)
                    };
                    assert!(
                        (dp - exact).abs() < 1e-10 * (1.0 + exact.abs()),
                        "n={n} p={p} k={k}"
                    );
                }
            }
        }
    }

    #[test]
    fn end_row_equals_quadrature_of_the_derivative() {
        for n in [1usize, 3, 8, 12] {
            let iv = LgInterval::new(n);
            for l in 0..=n {
                let q: f64 = (1..=n).map(|k| iv.weights[k - 1] * iv.d(k, l)).sum();
                let want = iv.end[l] - if l == 0 { 1.0 } else { 0.0 };
                assert!((q - want).abs() < 1e-11, "n={n} l={l}: {q} vs {want}");
            }
        }
    }

    #[test]
    fn interpolation_reproduces_polynomials() {
        let iv = LgInterval::new(8);
        let f = |t: f64| 1.0 + t - 2.0 * t.powi(5) + 0.5 * t.powi(8);
        let vals: Vec<f64> = iv.support.iter().map(|&t| f(t)).collect();
        for tau in [-1.0, -0.73, 0.1, 0.999, 1.0] {
            let b = iv.state_basis(tau);
            let v: f64 = b.iter().zip(&vals).map(|(a, c)| a * c).sum();
            assert!((v - f(tau)).abs() < 1e-12);
        }
        let g = |t: f64| 3.0 - t.powi(7);
        let vals: Vec<f64> = iv.support[1..].iter().map(|&t| g(t)).collect();
        for tau in [-1.0, 0.3, 1.0] {
            let b = iv.control_basis(tau);
            let v: f64 = b.iter().zip(&vals).map(|(a, c)| a * c).sum();
            assert!((v - g(tau)).abs() < 1e-12);
        }
    }
}
