//! The factorised KKT matrix of the equality rows and a working set of inequality rows
//! (sparse LDLᵀ of the regularised quasi-definite matrix), the QP's rows as sparse lists,
//! and the small dense solves of the Schur complement.

use super::{DUAL_REG, QpView};
use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

/// The QP's rows as sparse lists, and products with P.
pub(super) struct Rows {
    pub(super) rows: Vec<Vec<(usize, f64)>>,
    pub(super) norms: Vec<f64>,
}

impl Rows {
    pub(super) fn new(qp: &QpView) -> Rows {
        let m = qp.m_eq + qp.m_in;
        let mut rows = vec![Vec::new(); m];
        let (ar, ac, av) = qp.a;
        for i in 0..ar.len() {
            rows[ar[i]].push((ac[i], av[i]));
        }
        let norms = rows
            .iter()
            .map(|r| r.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt())
            .collect();
        Rows { rows, norms }
    }
    pub(super) fn dot(&self, r: usize, x: &[f64]) -> f64 {
        self.rows[r].iter().map(|&(c, a)| a * x[c]).sum()
    }
    pub(super) fn norm(&self, r: usize) -> f64 {
        self.norms[r]
    }
}

pub(super) fn p_times(qp: &QpView, x: &[f64]) -> Vec<f64> {
    let (pr, pc, pv) = qp.p;
    let mut y = vec![0.0; qp.nvar];
    for i in 0..pr.len() {
        y[pr[i]] += pv[i] * x[pc[i]];
        if pr[i] != pc[i] {
            y[pc[i]] += pv[i] * x[pr[i]];
        }
    }
    y
}

/// The factorised KKT matrix of the equality rows and a set of inequality rows:
/// [P Aᵀ; A −δI] with δ = `DUAL_REG` (refinement against the exact conditions is
/// `WorkingSet::refined_solution`).
pub(super) struct Kkt {
    pub(super) n: usize,
    pub(super) dim: usize,
    /// KKT index of every QP row in the matrix (None: not in it).
    pub(super) kidx: Vec<Option<usize>>,
    pub(super) f: QDLDLFactorisation<f64>,
}

impl Kkt {
    pub(super) fn new(qp: &QpView, in_set: &[bool]) -> Option<Kkt> {
        let n = qp.nvar;
        let m = qp.m_eq + qp.m_in;
        let mut kidx: Vec<Option<usize>> = Vec::with_capacity(m);
        let mut next = n;
        for &inside in in_set.iter().take(m) {
            if inside {
                kidx.push(Some(next));
                next += 1;
            } else {
                kidx.push(None);
            }
        }
        let dim = next;
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); dim];
        let (pr, pc, pv) = qp.p;
        for i in 0..pr.len() {
            cols[pc[i]].push((pr[i], pv[i]));
        }
        let (ar, ac, av) = qp.a;
        for i in 0..ar.len() {
            if let Some(k) = kidx[ar[i]] {
                cols[k].push((ac[i], av[i]));
            }
        }
        let mut colptr = Vec::with_capacity(dim + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        let mut diag_pos = vec![usize::MAX; dim];
        colptr.push(0);
        for (j, col) in cols.iter_mut().enumerate() {
            col.sort_unstable_by_key(|e| e.0);
            let start = rowval.len();
            for &(r, v) in col.iter() {
                if rowval.len() > start && *rowval.last().unwrap() == r {
                    *nzval.last_mut().unwrap() += v;
                } else {
                    rowval.push(r);
                    nzval.push(v);
                }
            }
            if rowval.len() == start || *rowval.last().unwrap() != j {
                rowval.push(j);
                nzval.push(0.0);
            }
            diag_pos[j] = rowval.len() - 1;
            colptr.push(rowval.len());
        }
        for &d in &diag_pos[n..dim] {
            nzval[d] -= DUAL_REG;
        }
        let k = CscMatrix::new(dim, dim, colptr, rowval, nzval);
        let mut signs = vec![1i8; dim];
        for s in signs.iter_mut().skip(n) {
            *s = -1;
        }
        let opts = QDLDLSettingsBuilder::default().Dsigns(signs).build().ok()?;
        let f = QDLDLFactorisation::new(&k, Some(opts)).ok()?;
        Some(Kkt { n, dim, kidx, f })
    }

    pub(super) fn solve(&mut self, v: &mut [f64]) {
        self.f.solve(v);
    }
}

/// Gaussian elimination with partial pivoting on a k×k row-major matrix; None if singular.
pub(super) fn dense_solve(mut a: Vec<f64>, b: &mut [f64], k: usize) -> Option<Vec<f64>> {
    let amax = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| a[i * k + c].abs().total_cmp(&a[j * k + c].abs()))?;
        if a[p * k + c].abs() <= 1e-13 * amax {
            return None;
        }
        if p != c {
            for j in 0..k {
                a.swap(p * k + j, c * k + j);
            }
            b.swap(p, c);
        }
        let piv = a[c * k + c];
        for i in c + 1..k {
            let f = a[i * k + c] / piv;
            if f != 0.0 {
                for j in c..k {
                    a[i * k + j] -= f * a[c * k + j];
                }
                b[i] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; k];
    for c in (0..k).rev() {
        let mut v = b[c];
        for j in c + 1..k {
            v -= a[c * k + j] * x[j];
        }
        x[c] = v / a[c * k + c];
    }
    Some(x)
}
