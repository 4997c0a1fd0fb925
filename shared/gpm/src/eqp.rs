//! The SQP's QPs once the active set has settled: guess the active inequality rows from the
//! previous QP, solve the equality-constrained QP (those rows as equalities, the others
//! dropped) by one sparse LDLᵀ factorisation of its KKT matrix, and accept the result only
//! if it satisfies the KKT conditions of the full QP — every dropped row feasible, every kept
//! row's multiplier ≥ 0. The QP is strictly convex (P ≻ 0 by the Hessian regularisation), so
//! a point passing that check is its unique solution, the one Clarabel would return; anything
//! else falls back to Clarabel. Near convergence one factorisation replaces ~16 interior-point
//! iterations, each of which factorises a larger KKT matrix (all bound rows included).

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

/// A QP min ½ΔᵀPΔ + qᵀΔ, AΔ + s = b, s ∈ {0}^m_eq × R+^m_in, as triplets (P upper, r ≤ c).
pub(crate) struct QpView<'a> {
    pub nvar: usize,
    pub p: (&'a [usize], &'a [usize], &'a [f64]),
    pub q: &'a [f64],
    pub a: (&'a [usize], &'a [usize], &'a [f64]),
    pub b: &'a [f64],
    pub m_eq: usize,
    pub m_in: usize,
}

/// Primal step and the full dual vector (equality rows, then inequality rows; 0 where
/// dropped), in Clarabel's convention PΔ + q + Aᵀz = 0.
pub(crate) struct EqpSolution {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    /// Slacks b − AΔ of all rows (0 on the equality rows).
    pub s: Vec<f64>,
}

/// Tolerances of the acceptance test, in the QP's scaled units.
const FEAS_TOL: f64 = 1e-7;
const DUAL_TOL: f64 = 1e-9;
/// Dual-block regularisation of the quasi-definite KKT matrix; removed again by iterative
/// refinement against the exact matrix.
const DUAL_REG: f64 = 1e-8;
const REFINE_STEPS: usize = 20;

fn diag(msg: &str) {
    if std::env::var("GPM_EQP_VERBOSE").is_ok() {
        eprintln!("    eqp rejected: {msg}");
    }
}

/// Rows (inequality indices) that a primal–dual point says are active: z > s.
pub(crate) fn active_from(z_in: &[f64], s_in: &[f64]) -> Vec<bool> {
    z_in.iter().zip(s_in).map(|(z, s)| z > s).collect()
}

/// Solves the QP on the active set `active` (length m_in) or returns None when the result
/// is not the solution of the full QP (or the factorisation failed).
pub(crate) fn solve_on_active_set(qp: &QpView, active: &[bool]) -> Option<EqpSolution> {
    // A few primal–dual active-set corrections: add violated dropped rows, drop kept rows
    // with negative multipliers, re-solve. Each try is one factorisation.
    let mut act = active.to_vec();
    for _ in 0..MAX_TRIES {
        match attempt(qp, &act) {
            Attempt::Solved(s) => return Some(s),
            Attempt::Adjust { add, drop } => {
                if add.is_empty() && drop.is_empty() {
                    return None;
                }
                for i in add {
                    act[i] = true;
                }
                for i in drop {
                    act[i] = false;
                }
            }
            Attempt::Failed => return None,
        }
    }
    diag("active-set corrections exhausted");
    None
}

const MAX_TRIES: usize = 10;

enum Attempt {
    Solved(EqpSolution),
    /// Inequality indices (0-based within the inequality rows) to add / drop.
    Adjust {
        add: Vec<usize>,
        drop: Vec<usize>,
    },
    Failed,
}

/// Solves the KKT system of the QP restricted to the equality rows and the `active`
/// inequality rows (as equalities): the step and the full dual vector.
fn attempt_raw(qp: &QpView, active: &[bool]) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = qp.nvar;
    let m = qp.m_eq + qp.m_in;
    debug_assert_eq!(active.len(), qp.m_in);
    // KKT index of every constraint row (None: dropped).
    let mut kidx: Vec<Option<usize>> = Vec::with_capacity(m);
    let mut next = n;
    for r in 0..m {
        if r < qp.m_eq || active[r - qp.m_eq] {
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
    // Exact matrix (for refinement) and the regularised one (for the factorisation).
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
    let exact = nzval.clone();
    let mut reg = nzval;
    for j in n..dim {
        reg[diag_pos[j]] -= DUAL_REG;
    }
    let k = CscMatrix::new(dim, dim, colptr.clone(), rowval.clone(), reg);
    let mut signs = vec![1i8; dim];
    for s in signs.iter_mut().skip(n) {
        *s = -1;
    }
    let opts = QDLDLSettingsBuilder::default().Dsigns(signs).build().ok()?;
    let mut f = QDLDLFactorisation::new(&k, Some(opts)).ok()?;
    let mut rhs = vec![0.0; dim];
    for v in 0..n {
        rhs[v] = -qp.q[v];
    }
    for r in 0..m {
        if let Some(k) = kidx[r] {
            rhs[k] = qp.b[r];
        }
    }
    let symv = |x: &[f64]| -> Vec<f64> {
        let mut y = vec![0.0; dim];
        for j in 0..dim {
            for p in colptr[j]..colptr[j + 1] {
                let i = rowval[p];
                y[i] += exact[p] * x[j];
                if i != j {
                    y[j] += exact[p] * x[i];
                }
            }
        }
        y
    };
    let mut sol = rhs.clone();
    f.solve(&mut sol);
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for _ in 0..REFINE_STEPS {
        let kx = symv(&sol);
        let mut res: Vec<f64> = rhs.iter().zip(&kx).map(|(a, b)| a - b).collect();
        if norm(&res) <= 1e-13 * (1.0 + norm(&rhs)) {
            break;
        }
        f.solve(&mut res);
        for (s, d) in sol.iter_mut().zip(&res) {
            *s += d;
        }
    }
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let x = sol[..n].to_vec();
    let mut z = vec![0.0; m];
    for r in 0..m {
        if let Some(k) = kidx[r] {
            z[r] = sol[k];
        }
    }
    Some((x, z))
}

fn attempt(qp: &QpView, active: &[bool]) -> Attempt {
    let Some((x, mut z)) = attempt_raw(qp, active) else {
        return Attempt::Failed;
    };
    let m = qp.m_eq + qp.m_in;
    let (ar, ac, av) = qp.a;
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    // The acceptance test: the full QP's KKT conditions.
    let mut ax = vec![0.0; m];
    for i in 0..ar.len() {
        ax[ar[i]] += av[i] * x[ac[i]];
    }
    let zmax = norm(&z).max(1.0);
    let mut s = vec![0.0; m];
    let (mut add, mut drop) = (Vec::new(), Vec::new());
    for r in 0..m {
        let tol = FEAS_TOL * (1.0 + qp.b[r].abs());
        if r < qp.m_eq {
            if (ax[r] - qp.b[r]).abs() > tol {
                diag(&format!("eq row {r} residual {:e}", ax[r] - qp.b[r]));
                return Attempt::Failed;
            }
        } else if active[r - qp.m_eq] {
            if (ax[r] - qp.b[r]).abs() > tol {
                diag(&format!("active row {r} residual {:e}", ax[r] - qp.b[r]));
                return Attempt::Failed;
            }
            if z[r] < -DUAL_TOL * zmax {
                drop.push(r - qp.m_eq);
            }
            z[r] = z[r].max(0.0);
        } else if ax[r] > qp.b[r] + tol {
            add.push(r - qp.m_eq);
        } else {
            s[r] = (qp.b[r] - ax[r]).max(0.0);
        }
    }
    if add.is_empty() && drop.is_empty() {
        Attempt::Solved(EqpSolution { x, z, s })
    } else {
        diag(&format!("adjust: +{} −{}", add.len(), drop.len()));
        Attempt::Adjust { add, drop }
    }
}

/// Least-squares multipliers of the equality rows, y = argmin ‖q + A_eqᵀy‖ (from the KKT
/// system with P = I and no inequality rows), as a full dual vector (inequality duals 0).
/// One factorisation: a cheap stand-in for the multiplier-only first QP.
pub(crate) fn least_squares_duals(qp: &QpView) -> Option<Vec<f64>> {
    let ones = vec![1.0; qp.nvar];
    let idx: Vec<usize> = (0..qp.nvar).collect();
    let zeros = vec![0.0; qp.m_eq + qp.m_in];
    let view = QpView {
        nvar: qp.nvar,
        p: (&idx, &idx, &ones),
        q: qp.q,
        a: qp.a,
        b: &zeros,
        m_eq: qp.m_eq,
        m_in: qp.m_in,
    };
    let none = vec![false; qp.m_in];
    attempt_raw(&view, &none).map(|(_, z)| z)
}
