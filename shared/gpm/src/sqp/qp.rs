//! The QP of one SQP iteration in Clarabel's form, its sparse assembly (triplets with a
//! pattern fixed across iterations, so that Clarabel's data can be updated in place) and
//! its solve by Clarabel.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Triplets of a sparse matrix in a fixed generation order, so that the same code path
/// always yields the same pattern (structural zeros included) and Clarabel can be updated.
#[derive(Default)]
pub(crate) struct Triplets {
    pub(crate) r: Vec<usize>,
    pub(crate) c: Vec<usize>,
    pub(crate) v: Vec<f64>,
}

impl Triplets {
    /// Ax, for `rows` rows.
    pub(crate) fn mul(&self, x: &[f64], rows: usize) -> Vec<f64> {
        let mut y = vec![0.0; rows];
        for ((&r, &c), &v) in self.r.iter().zip(&self.c).zip(&self.v) {
            y[r] += v * x[c];
        }
        y
    }

    /// Aᵀy, over `cols` columns.
    pub(crate) fn mul_t(&self, y: &[f64], cols: usize) -> Vec<f64> {
        let mut x = vec![0.0; cols];
        for ((&r, &c), &v) in self.r.iter().zip(&self.c).zip(&self.v) {
            x[c] += v * y[r];
        }
        x
    }

    pub(crate) fn with_capacity(n: usize) -> Triplets {
        Triplets {
            r: Vec::with_capacity(n),
            c: Vec::with_capacity(n),
            v: Vec::with_capacity(n),
        }
    }

    #[inline]
    pub(crate) fn push(&mut self, r: usize, c: usize, v: f64) {
        self.r.push(r);
        self.c.push(c);
        self.v.push(v);
    }
}

/// The CSC pattern of a triplet list and, for every triplet, its slot in nzval.
pub(crate) struct Pattern {
    pub(crate) r: Vec<usize>,
    pub(crate) c: Vec<usize>,
    pub(crate) colptr: Vec<usize>,
    pub(crate) rowval: Vec<usize>,
    pub(crate) slot: Vec<usize>,
}

impl Pattern {
    pub(crate) fn new(t: &Triplets, ncols: usize) -> Pattern {
        // Triplet indices in (column, row) order: a counting sort by row, then a stable one
        // by column (linear; a comparison sort of the KKT's triplets was 1.9 % of a leg).
        let by = |keys: &[usize], order: &[usize]| -> Vec<usize> {
            let mut start = vec![0usize; keys.iter().max().map_or(0, |k| k + 1) + 1];
            for &i in order {
                start[keys[i] + 1] += 1;
            }
            for k in 1..start.len() {
                start[k] += start[k - 1];
            }
            let mut out = vec![0usize; order.len()];
            for &i in order {
                out[start[keys[i]]] = i;
                start[keys[i]] += 1;
            }
            out
        };
        let all: Vec<usize> = (0..t.r.len()).collect();
        let idx = by(&t.c, &by(&t.r, &all));
        let mut colptr = vec![0usize; ncols + 1];
        let mut rowval = Vec::with_capacity(idx.len());
        let mut slot = vec![0usize; idx.len()];
        let mut last: Option<(usize, usize)> = None;
        for &i in &idx {
            let key = (t.c[i], t.r[i]);
            if last != Some(key) {
                rowval.push(t.r[i]);
                colptr[t.c[i] + 1] += 1;
                last = Some(key);
            }
            slot[i] = rowval.len() - 1;
        }
        for c in 0..ncols {
            colptr[c + 1] += colptr[c];
        }
        Pattern {
            r: t.r.clone(),
            c: t.c.clone(),
            colptr,
            rowval,
            slot,
        }
    }
    pub(crate) fn same(&self, t: &Triplets) -> bool {
        self.r == t.r && self.c == t.c
    }
    pub(crate) fn values(&self, t: &Triplets) -> Vec<f64> {
        let mut nz = vec![0.0; self.rowval.len()];
        for (s, v) in self.slot.iter().zip(&t.v) {
            nz[*s] += v;
        }
        nz
    }
    pub(crate) fn csc(&self, m: usize, t: &Triplets) -> CscMatrix<f64> {
        CscMatrix::new(
            m,
            self.colptr.len() - 1,
            self.colptr.clone(),
            self.rowval.clone(),
            self.values(t),
        )
    }
}

/// A QP in Clarabel's form: min ½ΔᵀPΔ + qᵀΔ, AΔ + s = b, s ∈ {0}^m_eq × R+^m_in.
pub(super) struct Qp {
    pub(super) p: Triplets,
    pub(super) q: Vec<f64>,
    pub(super) a: Triplets,
    pub(super) b: Vec<f64>,
    pub(super) m_eq: usize,
    pub(super) m_in: usize,
    pub(super) nvar: usize,
}

impl Qp {
    /// The QP as the active-set module reads it.
    pub(super) fn view(&self) -> crate::active_set::QpView<'_> {
        crate::active_set::QpView {
            nvar: self.nvar,
            p: (&self.p.r, &self.p.c, &self.p.v),
            q: &self.q,
            a: (&self.a.r, &self.a.c, &self.a.v),
            b: &self.b,
            m_eq: self.m_eq,
            m_in: self.m_in,
        }
    }
}

pub(super) struct CachedQp {
    pub(super) solver: DefaultSolver<f64>,
    pub(super) pp: Pattern,
    pub(super) pa: Pattern,
    pub(super) m_eq: usize,
    pub(super) m_in: usize,
}

pub(super) struct QpResult {
    pub(super) status: SolverStatus,
    pub(super) x: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) iterations: usize,
}

pub(super) fn qp_settings(tol: f64, equilibrate: bool) -> DefaultSettings<f64> {
    // Presolve and zero-dropping off: both forbid data updates later.
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .max_iter(200)
        .equilibrate_enable(equilibrate)
        .build()
        .expect("valid Clarabel settings")
}

pub(super) fn solve_qp(
    qp: &Qp,
    cache: &mut Option<CachedQp>,
    tol: f64,
    equilibrate: bool,
    reuse: bool,
    rebuilds: &mut usize,
) -> QpResult {
    let m = qp.m_eq + qp.m_in;
    let reusable = reuse
        && cache.as_ref().is_some_and(|c| {
            c.m_eq == qp.m_eq && c.m_in == qp.m_in && c.pp.same(&qp.p) && c.pa.same(&qp.a)
        });
    let fresh = |cache: &mut Option<CachedQp>, rebuilds: &mut usize| -> Option<()> {
        let pp = Pattern::new(&qp.p, qp.nvar);
        let pa = Pattern::new(&qp.a, qp.nvar);
        let cones = [
            SupportedConeT::ZeroConeT(qp.m_eq),
            SupportedConeT::NonnegativeConeT(qp.m_in),
        ];
        let solver = DefaultSolver::new(
            &pp.csc(qp.nvar, &qp.p),
            &qp.q,
            &pa.csc(m, &qp.a),
            &qp.b,
            &cones,
            qp_settings(tol, equilibrate),
        )
        .ok()?;
        *rebuilds += 1;
        *cache = Some(CachedQp {
            solver,
            pp,
            pa,
            m_eq: qp.m_eq,
            m_in: qp.m_in,
        });
        Some(())
    };
    let ok = if reusable {
        let c = cache.as_mut().unwrap();
        let pv = c.pp.values(&qp.p);
        let av = c.pa.values(&qp.a);
        let upd = c.solver.update_P(&pv).is_ok()
            && c.solver.update_A(&av).is_ok()
            && c.solver.update_q(&qp.q).is_ok()
            && c.solver.update_b(&qp.b).is_ok();
        upd || fresh(cache, rebuilds).is_some()
    } else {
        fresh(cache, rebuilds).is_some()
    };
    if !ok {
        return QpResult {
            status: SolverStatus::NumericalError,
            x: vec![],
            z: vec![],
            s: vec![],
            iterations: 0,
        };
    }
    let c = cache.as_mut().unwrap();
    c.solver.solve();
    let s = &c.solver.solution;
    QpResult {
        status: s.status,
        x: s.x.clone(),
        z: s.z.clone(),
        s: s.s.clone(),
        iterations: s.iterations as usize,
    }
}

/// Diagnostic: nnz of the LDLᵀ factor of the QP's KKT matrix under Clarabel's own AMD
/// ordering (logical factorisation only), with its dimension and nnz of the upper triangle.
pub(super) fn kkt_fill(qp: &Qp) -> (usize, usize, usize) {
    let n = qp.nvar;
    let m = qp.m_eq + qp.m_in;
    let dim = n + m;
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); dim];
    for (&r, &c) in qp.p.r.iter().zip(&qp.p.c) {
        cols[c].push(r);
    }
    for (&r, &c) in qp.a.r.iter().zip(&qp.a.c) {
        cols[n + r].push(c);
    }
    for (i, col) in cols.iter_mut().enumerate() {
        col.push(i);
        col.sort_unstable();
        col.dedup();
    }
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    for col in &cols {
        rowval.extend_from_slice(col);
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    let k = CscMatrix::new(dim, dim, colptr, rowval, vec![1.0; nnz]);
    let opts = clarabel::qdldl::QDLDLSettingsBuilder::default()
        .logical(true)
        .build()
        .unwrap();
    let f = clarabel::qdldl::QDLDLFactorisation::new(&k, Some(opts)).expect("kkt");
    (dim, nnz, f.nnzL())
}

pub(super) fn qp_ok(s: SolverStatus) -> bool {
    matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved)
}
