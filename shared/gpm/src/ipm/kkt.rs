//! The interior-point method's Newton system: the symmetric KKT matrix
//! [W + Σ_z + δ_w I, A_eqᵀ, A_inᵀ; A_eq, −δ_c I, 0; A_in, 0, −Σ⁻¹], factorised by sparse
//! LDLᵀ (QDLDL, no pivoting) whose pattern is fixed for a solve, so that the fill-reducing
//! ordering and the symbolic factorisation are made once and each iteration only
//! refactorises. The inertia read from D must be (n, m, 0); otherwise δ_w grows (and δ_c
//! appears) until it is, as in IPOPT.

use crate::sqp::qp::{Pattern, Triplets};
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

pub(super) struct Kkt {
    n: usize,
    m_eq: usize,
    m_in: usize,
    pattern: Pattern,
    factor: Option<QDLDLFactorisation<f64>>,
    /// Every slot of the matrix's nonzeros, for `update_values`.
    slots: Vec<usize>,
    /// Numerical factorisations so far.
    pub(super) factorisations: usize,
}

impl Kkt {
    pub(super) fn new(n: usize, m_eq: usize, m_in: usize, w: &Triplets, a: &Triplets) -> Kkt {
        let t = Self::triplets(
            n,
            m_eq,
            m_in,
            w,
            a,
            &vec![0.0; n],
            &vec![1.0; m_in],
            0.0,
            0.0,
        );
        let pattern = Pattern::new(&t, n + m_eq + m_in);
        let nnz = pattern.values(&t).len();
        Kkt {
            n,
            m_eq,
            m_in,
            pattern,
            factor: None,
            slots: (0..nnz).collect(),
            factorisations: 0,
        }
    }

    /// The upper triangle as triplets, always in the same order.
    #[allow(clippy::too_many_arguments)]
    fn triplets(
        n: usize,
        m_eq: usize,
        m_in: usize,
        w: &Triplets,
        a: &Triplets,
        sigma_z: &[f64],
        inv_sigma: &[f64],
        dw: f64,
        dc: f64,
    ) -> Triplets {
        let mut t = Triplets::default();
        for ((&r, &c), &v) in w.r.iter().zip(&w.c).zip(&w.v) {
            t.push(r, c, v);
        }
        for (v, s) in sigma_z.iter().enumerate() {
            t.push(v, v, s + dw);
        }
        for ((&r, &c), &v) in a.r.iter().zip(&a.c).zip(&a.v) {
            t.push(c, n + r, v);
        }
        for r in 0..m_eq {
            t.push(n + r, n + r, -dc);
        }
        for i in 0..m_in {
            t.push(n + m_eq + i, n + m_eq + i, -inv_sigma[i]);
        }
        t
    }

    /// Solves the Newton system for `rhs`, shifting W by δ_w (starting near the last shift
    /// that worked) until the inertia is right; the solution and the δ_w used. None when
    /// no shift up to 1e20 gives the right inertia.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve(
        &mut self,
        w: &Triplets,
        a: &Triplets,
        sigma_z: &[f64],
        inv_sigma: &[f64],
        rhs: &[f64],
        dw_last: f64,
    ) -> Option<(Vec<f64>, f64)> {
        let (n, m_eq, m_in) = (self.n, self.m_eq, self.m_in);
        // After an iteration that needed a shift, start from a third of it rather than from
        // none: the Hessian's curvature changes slowly, and the unshifted factorisation
        // that would fail costs as much as the one that succeeds.
        let (mut dw, mut dc) = if dw_last > 0.0 {
            ((dw_last / 3.0).max(1e-20), 1e-8)
        } else {
            (0.0f64, 0.0f64)
        };
        loop {
            let t = Self::triplets(n, m_eq, m_in, w, a, sigma_z, inv_sigma, dw, dc);
            self.factorisations += 1;
            let ok = match self.factor.as_mut() {
                Some(f) => {
                    f.update_values(&self.slots, &self.pattern.values(&t));
                    f.refactor().is_ok()
                }
                None => {
                    let settings = QDLDLSettingsBuilder::default()
                        .regularize_enable(false)
                        .build()
                        .expect("valid QDLDL settings");
                    match QDLDLFactorisation::new(
                        &self.pattern.csc(n + m_eq + m_in, &t),
                        Some(settings),
                    ) {
                        Ok(f) => {
                            tracing::debug!(
                                "ipm KKT: dimension {} ({n} variables, {m_eq} equality and {m_in} inequality rows), nnz {} in the upper triangle, {} in L",
                                n + m_eq + m_in,
                                f.nnzA(),
                                f.nnzL()
                            );
                            self.factor = Some(f);
                            true
                        }
                        Err(_) => false,
                    }
                }
            };
            let f = self.factor.as_mut();
            if ok
                && let Some(f) = f
                && f.positive_inertia() == n
                && f.D.iter().all(|d| d.is_finite() && *d != 0.0)
            {
                let mut x = rhs.to_vec();
                f.solve(&mut x);
                if x.iter().all(|v| v.is_finite()) {
                    return Some((x, dw));
                }
            }
            if dc == 0.0 {
                dc = 1e-8;
            }
            dw = if dw == 0.0 {
                1e-4
            } else if dw_last == 0.0 {
                100.0 * dw
            } else {
                8.0 * dw
            };
            if dw > 1e20 {
                return None;
            }
        }
    }
}
