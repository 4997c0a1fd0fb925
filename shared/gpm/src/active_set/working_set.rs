//! The working set of the dual active-set method: the factorised matrix K plus the rows
//! that joined or left it since, through a dense Schur complement.

use super::kkt::{Kkt, Rows, dense_solve, p_times};
use super::{QpView, REFINE_STEPS, diag, norm_inf};

/// A column of the Schur complement: a row that joined the working set but is not in the
/// factorised matrix, or a factorised row that left it (its multiplier held at 0).
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Change {
    Added(usize),
    Dropped(usize),
}

/// The working set as the factorised matrix K plus changes C: the bordered system
/// [K C; Cᵀ 0] with S = CᵀK⁻¹C kept dense.
pub(super) struct WorkingSet<'a> {
    pub(super) qp: &'a QpView<'a>,
    pub(super) rows: &'a Rows,
    pub(super) kkt: Kkt,
    pub(super) changes: Vec<Change>,
    /// K⁻¹c for every change column.
    pub(super) kinv_c: Vec<Vec<f64>>,
    /// S = CᵀK⁻¹C, row-major, changes.len()².
    pub(super) s: Vec<f64>,
    /// K⁻¹[−q; b] for the full solution.
    pub(super) kinv_rhs: Vec<f64>,
    pub(super) in_set: Vec<bool>,
}

impl<'a> WorkingSet<'a> {
    pub(super) fn new(qp: &'a QpView<'a>, rows: &'a Rows, in_set: Vec<bool>) -> Option<Self> {
        let mut kkt = Kkt::new(qp, &in_set)?;
        let mut kinv_rhs = vec![0.0; kkt.dim];
        for (v, q) in kinv_rhs.iter_mut().zip(qp.q) {
            *v = -q;
        }
        for (r, k) in kkt.kidx.iter().enumerate() {
            if let Some(i) = k {
                kinv_rhs[*i] = qp.b[r];
            }
        }
        kkt.solve(&mut kinv_rhs);
        if !kinv_rhs.iter().all(|v| v.is_finite()) {
            diag("factorisation not finite");
            return None;
        }
        Some(WorkingSet {
            qp,
            rows,
            kkt,
            changes: Vec::new(),
            kinv_c: Vec::new(),
            s: Vec::new(),
            kinv_rhs,
            in_set,
        })
    }

    /// cᵀv for the column of `ch`.
    pub(super) fn col_dot(&self, ch: Change, v: &[f64]) -> f64 {
        match ch {
            Change::Added(r) => self.rows.dot(r, v),
            Change::Dropped(r) => v[self.kkt.kidx[r].unwrap()],
        }
    }

    /// K⁻¹[a_r; 0].
    pub(super) fn kinv_row(&mut self, r: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.kkt.dim];
        for &(c, a) in &self.rows.rows[r] {
            v[c] += a;
        }
        self.kkt.solve(&mut v);
        v
    }

    pub(super) fn push_change(&mut self, ch: Change, kinv: Vec<f64>) {
        let k = self.changes.len();
        let mut s = vec![0.0; (k + 1) * (k + 1)];
        for i in 0..k {
            for j in 0..k {
                s[i * (k + 1) + j] = self.s[i * k + j];
            }
        }
        for i in 0..k {
            let v = self.col_dot(self.changes[i], &kinv);
            s[i * (k + 1) + k] = v;
            s[k * (k + 1) + i] = v;
        }
        s[k * (k + 1) + k] = self.col_dot(ch, &kinv);
        self.s = s;
        self.changes.push(ch);
        self.kinv_c.push(kinv);
    }

    pub(super) fn remove_change(&mut self, idx: usize) {
        let k = self.changes.len();
        let mut s = Vec::with_capacity((k - 1) * (k - 1));
        for i in (0..k).filter(|&i| i != idx) {
            for j in (0..k).filter(|&j| j != idx) {
                s.push(self.s[i * k + j]);
            }
        }
        self.s = s;
        self.changes.remove(idx);
        self.kinv_c.remove(idx);
    }

    pub(super) fn add_row(&mut self, r: usize, kinv_ar: Vec<f64>) {
        self.in_set[r] = true;
        if let Some(i) = self.changes.iter().position(|&c| c == Change::Dropped(r)) {
            self.remove_change(i);
        } else {
            self.push_change(Change::Added(r), kinv_ar);
        }
    }

    pub(super) fn drop_row(&mut self, r: usize) {
        self.in_set[r] = false;
        if let Some(i) = self.changes.iter().position(|&c| c == Change::Added(r)) {
            self.remove_change(i);
        } else {
            let mut e = vec![0.0; self.kkt.dim];
            e[self.kkt.kidx[r].unwrap()] = 1.0;
            self.kkt.solve(&mut e);
            self.push_change(Change::Dropped(r), e);
        }
    }

    /// Solves the bordered system given w = K⁻¹r and the right-hand sides of the added
    /// rows (`added_rhs(row)`): the primal part and a multiplier for every row (0 outside
    /// the working set).
    pub(super) fn finish(
        &self,
        w: &[f64],
        added_rhs: impl Fn(usize) -> f64,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let k = self.changes.len();
        let mut rhs: Vec<f64> = self
            .changes
            .iter()
            .map(|&ch| {
                self.col_dot(ch, w)
                    - match ch {
                        Change::Added(r) => added_rhs(r),
                        Change::Dropped(_) => 0.0,
                    }
            })
            .collect();
        let sigma = dense_solve(self.s.clone(), &mut rhs, k)?;
        let mut v = w.to_vec();
        for (sj, col) in sigma.iter().zip(&self.kinv_c) {
            for (a, b) in v.iter_mut().zip(col) {
                *a -= sj * b;
            }
        }
        let m = self.in_set.len();
        let mut z = vec![0.0; m];
        for r in 0..m {
            if self.in_set[r]
                && let Some(i) = self.kkt.kidx[r]
            {
                z[r] = v[i];
            }
        }
        for (&ch, &sj) in self.changes.iter().zip(&sigma) {
            if let Change::Added(r) = ch {
                z[r] = sj;
            }
        }
        v.truncate(self.kkt.n);
        Some((v, z))
    }

    /// The minimiser on the working set.
    pub(super) fn solution(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.finish(&self.kinv_rhs, |r| self.qp.b[r])
    }

    /// The primal and dual change per unit multiplier on row r (not in the set), from
    /// K⁻¹[a_r; 0].
    pub(super) fn direction(&self, kinv_ar: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let w: Vec<f64> = kinv_ar.iter().map(|v| -v).collect();
        self.finish(&w, |_| 0.0)
    }

    /// The minimiser on the working set, refined against the exact KKT conditions of the
    /// working set (the factor is regularised).
    pub(super) fn refined_solution(&mut self) -> Option<(Vec<f64>, Vec<f64>)> {
        let (mut x, mut z) = self.solution()?;
        let m = self.in_set.len();
        for _ in 0..REFINE_STEPS {
            // Residuals of Px + Aᵀz = −q and a_rᵀx = b_r on the working rows.
            let mut gx = p_times(self.qp, &x);
            for (r, zr) in z.iter().enumerate() {
                if *zr != 0.0 {
                    for &(c, a) in &self.rows.rows[r] {
                        gx[c] += a * zr;
                    }
                }
            }
            let rx: Vec<f64> = gx.iter().zip(self.qp.q).map(|(g, q)| -q - g).collect();
            let rr: Vec<f64> = (0..m)
                .map(|r| {
                    if self.in_set[r] {
                        self.qp.b[r] - self.rows.dot(r, &x)
                    } else {
                        0.0
                    }
                })
                .collect();
            if norm_inf(&rx).max(norm_inf(&rr)) <= 1e-12 * (1.0 + norm_inf(self.qp.q)) {
                break;
            }
            let mut w = vec![0.0; self.kkt.dim];
            w[..self.kkt.n].copy_from_slice(&rx);
            for r in 0..m {
                if self.in_set[r]
                    && let Some(i) = self.kkt.kidx[r]
                {
                    w[i] = rr[r];
                }
            }
            self.kkt.solve(&mut w);
            let (dx, dz) = self.finish(&w, |r| rr[r])?;
            for (a, b) in x.iter_mut().zip(&dx) {
                *a += b;
            }
            for (a, b) in z.iter_mut().zip(&dz) {
                *a += b;
            }
        }
        Some((x, z))
    }
}
