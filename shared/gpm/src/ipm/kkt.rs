//! The interior-point method's Newton system. The full system is
//! [W + Σ_z + δ_w I, A_eqᵀ, A_inᵀ; A_eq, −δ_c I, 0; A_in, 0, −Σ⁻¹]; the inequality rows are
//! condensed out of it (their multiplier steps are Σ(A_in Δz − r_in)), so what is factorised
//! is [W + Σ_z + A_inᵀ Σ A_in + δ_w I, A_eqᵀ; A_eq, −δ_c I] — the inequality rows (the
//! polynomials' bounds between the nodes, the domes) only add to the interval blocks the
//! defects already couple. Sparse LDLᵀ without pivoting by supernodes (`crate::supernodal`,
//! decision 0028) on a pattern fixed for a solve, so that the fill-reducing ordering and the
//! symbolic factorisation are made once and each iteration only refactorises. The inertia
//! read from D must be (n, m_eq, 0); otherwise δ_w grows (and δ_c appears) until it is, as
//! in IPOPT.

use crate::sqp::qp::{Pattern, Triplets};
use crate::supernodal::Supernodal;

/// One iteration's parts of the Newton system: the Lagrangian's Hessian W (upper triangle),
/// the constraint rows A (equality rows first; its triplets in the same order every
/// iteration of a solve), the bound barrier's diagonal Σ_z and the inequality slacks' Σ⁻¹.
pub(super) struct Newton<'a> {
    pub w: &'a Triplets,
    pub a: &'a Triplets,
    pub sigma_z: &'a [f64],
    pub inv_sigma: &'a [f64],
}

pub(super) struct Kkt {
    n: usize,
    m_eq: usize,
    m_in: usize,
    /// Per inequality row, the indices of its entries in A's triplets.
    in_rows: Vec<Vec<usize>>,
    pattern: Pattern,
    factor: Option<Supernodal>,
    /// Each entry's place in the factor's blocks, in `entries`' order.
    place: Vec<usize>,
    /// Numerical factorisations so far.
    pub(super) factorisations: usize,
}

impl Kkt {
    pub(super) fn new(n: usize, m_eq: usize, m_in: usize, w: &Triplets, a: &Triplets) -> Kkt {
        let mut in_rows = vec![Vec::new(); m_in];
        for (k, &r) in a.r.iter().enumerate() {
            if r >= m_eq {
                in_rows[r - m_eq].push(k);
            }
        }
        let mut kkt = Kkt {
            n,
            m_eq,
            m_in,
            in_rows,
            pattern: Pattern::new(&Triplets::default(), 0),
            factor: None,
            place: Vec::new(),
            factorisations: 0,
        };
        let parts = Newton {
            w,
            a,
            sigma_z: &vec![0.0; n],
            inv_sigma: &vec![1.0; m_in],
        };
        let mut t = Triplets::default();
        kkt.entries(&parts, 0.0, 0.0, |r, c, v| t.push(r, c, v));
        kkt.pattern = Pattern::new(&t, n + m_eq);
        kkt
    }

    /// Every entry of the condensed matrix's upper triangle, `put(row, column, value)`,
    /// always in the same order (duplicates are summed by the pattern).
    fn entries(&self, p: &Newton, dw: f64, dc: f64, mut put: impl FnMut(usize, usize, f64)) {
        let (n, m_eq, a) = (self.n, self.m_eq, p.a);
        for ((&r, &c), &v) in p.w.r.iter().zip(&p.w.c).zip(&p.w.v) {
            put(r, c, v);
        }
        for (v, s) in p.sigma_z.iter().enumerate() {
            put(v, v, s + dw);
        }
        // A_inᵀ Σ A_in, row by row.
        for (i, row) in self.in_rows.iter().enumerate() {
            let s = 1.0 / p.inv_sigma[i];
            for (q, &j) in row.iter().enumerate() {
                for &k in &row[q..] {
                    let (cj, ck) = (a.c[j], a.c[k]);
                    // Two entries of one column (summed in A) meet twice on the diagonal.
                    let twice = if j != k && cj == ck { 2.0 } else { 1.0 };
                    put(cj.min(ck), cj.max(ck), twice * s * a.v[j] * a.v[k]);
                }
            }
        }
        for ((&r, &c), &v) in a.r.iter().zip(&a.c).zip(&a.v) {
            if r < m_eq {
                put(c, n + r, v);
            }
        }
        for r in 0..m_eq {
            put(n + r, n + r, -dc);
        }
    }

    /// The factor's structure for this solve's pattern, and each entry's place in it.
    fn symbolic(&mut self) -> Option<Supernodal> {
        let (n, m_eq, m_in) = (self.n, self.m_eq, self.m_in);
        let dim = n + m_eq;
        let pattern = &self.pattern;
        let f = Supernodal::new(dim, &pattern.colptr, &pattern.rowval)?;
        let (supernodes, nnz_l, macs) = f.sizes();
        tracing::debug!(
            "ipm KKT: dimension {dim} ({n} variables, {m_eq} equality rows; {m_in} inequality rows condensed), nnz {} in the upper triangle, {nnz_l} in L in {supernodes} supernodes, {macs} multiply-adds per factorisation",
            pattern.rowval.len()
        );
        self.place = pattern.slot.iter().map(|&k| f.slots()[k]).collect();
        Some(f)
    }

    /// Factorises the matrix into `f`, each entry written straight into its place in the
    /// factor's blocks (no triplet list per iteration: building one was about a quarter of
    /// the instructions in a profile); true when the inertia is (n, m_eq, 0).
    fn factor(&self, f: &mut Supernodal, p: &Newton, dw: f64, dc: f64) -> bool {
        let place = &self.place;
        let assemble = |val: &mut [f64]| {
            let mut t = 0;
            self.entries(p, dw, dc, |_, _, v| {
                val[place[t]] += v;
                t += 1;
            });
        };
        f.factor_with(assemble, self.n).is_ok()
    }

    /// r1 + A_inᵀ Σ r3, r2: the condensed system's right-hand side.
    fn condensed_rhs(&self, p: &Newton, rhs: &[f64]) -> Vec<f64> {
        let (n, m_eq) = (self.n, self.m_eq);
        let (a, inv_sigma) = (p.a, p.inv_sigma);
        let mut rc = rhs[..n + m_eq].to_vec();
        for (i, row) in self.in_rows.iter().enumerate() {
            let sr = rhs[n + m_eq + i] / inv_sigma[i];
            for &k in row {
                rc[a.c[k]] += a.v[k] * sr;
            }
        }
        rc
    }

    /// The condensed solution `x` extended by the inequality multipliers' steps
    /// Δλ = Σ(A_in Δz − r3).
    fn expand(&self, p: &Newton, rhs: &[f64], mut x: Vec<f64>) -> Vec<f64> {
        let (n, m_eq) = (self.n, self.m_eq);
        let (a, inv_sigma) = (p.a, p.inv_sigma);
        let dl: Vec<f64> = self
            .in_rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let a_dz: f64 = row.iter().map(|&k| a.v[k] * x[a.c[k]]).sum();
                (a_dz - rhs[n + m_eq + i]) / inv_sigma[i]
            })
            .collect();
        x.extend(dl);
        x
    }

    /// Solves the full system for another right-hand side with the factorisation the last
    /// `solve` made (the same `p`); None when it has none or the solution is not finite.
    pub(super) fn resolve(&mut self, p: &Newton, rhs: &[f64]) -> Option<Vec<f64>> {
        let mut x = self.condensed_rhs(p, rhs);
        self.factor.as_ref()?.solve(&mut x);
        x.iter()
            .all(|v| v.is_finite())
            .then(|| self.expand(p, rhs, x))
    }

    /// Solves the full Newton system for `rhs` (n + m_eq + m_in) through the condensed one,
    /// shifting W by δ_w (starting near the last shift that worked) until the inertia is
    /// right, and at least `dw_min`; the solution and the δ_w used. None when no shift up to
    /// 1e20 gives the right inertia.
    pub(super) fn solve(
        &mut self,
        p: &Newton,
        rhs: &[f64],
        dw_last: f64,
        dw_min: f64,
    ) -> Option<(Vec<f64>, f64)> {
        let rc = self.condensed_rhs(p, rhs);
        // After an iteration that needed a shift, start from a third of it rather than from
        // none: the Hessian's curvature changes slowly, and the unshifted factorisation
        // that would fail costs as much as the one that succeeds.
        let (mut dw, mut dc) = if dw_last > 0.0 || dw_min > 0.0 {
            ((dw_last / 3.0).max(dw_min).max(1e-20), 1e-8)
        } else {
            (0.0f64, 0.0f64)
        };
        if self.factor.is_none() {
            self.factor = Some(self.symbolic()?);
        }
        loop {
            self.factorisations += 1;
            let mut f = self.factor.take()?;
            let factorised = self.factor(&mut f, p, dw, dc);
            let f = self.factor.insert(f);
            if factorised {
                let mut x = rc.clone();
                f.solve(&mut x);
                if x.iter().all(|v| v.is_finite()) {
                    return Some((self.expand(p, rhs, x), dw));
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
