//! The dual active-set method against Clarabel on seeded random QPs.

use super::*;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Deterministic numbers in [−1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

struct Case {
    n: usize,
    p: (Vec<usize>, Vec<usize>, Vec<f64>),
    q: Vec<f64>,
    a: (Vec<usize>, Vec<usize>, Vec<f64>),
    b: Vec<f64>,
    m_eq: usize,
    m_in: usize,
}

impl Case {
    fn view(&self) -> QpView<'_> {
        QpView {
            nvar: self.n,
            p: (&self.p.0, &self.p.1, &self.p.2),
            q: &self.q,
            a: (&self.a.0, &self.a.1, &self.a.2),
            b: &self.b,
            m_eq: self.m_eq,
            m_in: self.m_in,
        }
    }
}

/// A strictly convex QP shaped like the SQP's: a few dense equality rows, box bounds on
/// every variable as single-entry rows, and degenerate general rows — a bound repeated
/// with a tighter right-hand side (violated while the looser one is working, and
/// dependent on it), and a row equal to the sum of two upper-bound rows (dependent when
/// both are active).
fn case(g: &mut Lcg) -> Case {
    let n = 24;
    let m_eq = 6;
    let (mut pr, mut pc, mut pv) = (vec![], vec![], vec![]);
    // P = MᵀM + 1e-3·I with a sparse M.
    let mut dense = vec![0.0; n * n];
    for _ in 0..3 * n {
        let (i, j, v) = (
            ((g.next() + 1.0) * 0.5 * n as f64) as usize % n,
            ((g.next() + 1.0) * 0.5 * n as f64) as usize % n,
            g.next(),
        );
        // v²·(e_i + e_j)(e_i + e_j)ᵀ
        for &(a, b) in &[(i, i), (i, j), (j, i), (j, j)] {
            dense[a * n + b] += v * v;
        }
    }
    for i in 0..n {
        dense[i * n + i] += 1e-3;
        for j in i..n {
            if dense[i * n + j] != 0.0 {
                pr.push(i);
                pc.push(j);
                pv.push(dense[i * n + j]);
            }
        }
    }
    let q: Vec<f64> = (0..n).map(|_| 3.0 * g.next()).collect();
    let (mut ar, mut ac, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    for r in 0..m_eq {
        for c in 0..n {
            if g.next() > 0.3 {
                ar.push(r);
                ac.push(c);
                av.push(g.next());
            }
        }
        b.push(0.2 * g.next());
    }
    let mut row = m_eq;
    let mut push = |cols: &[(usize, f64)], rhs: f64, ar: &mut Vec<usize>, b: &mut Vec<f64>| {
        for &(c, v) in cols {
            ar.push(row);
            ac.push(c);
            av.push(v);
        }
        b.push(rhs);
        row += 1;
    };
    let hi: Vec<f64> = (0..n).map(|_| 0.3 + 0.2 * g.next()).collect();
    for v in 0..n {
        push(&[(v, -1.0)], 0.4, &mut ar, &mut b);
        push(&[(v, 1.0)], hi[v], &mut ar, &mut b);
    }
    push(&[(0, 1.0)], hi[0] - 0.05, &mut ar, &mut b);
    push(&[(1, 1.0), (2, 1.0)], hi[1] + hi[2], &mut ar, &mut b);
    let m_in = row - m_eq;
    Case {
        n,
        p: (pr, pc, pv),
        q,
        a: (ar, ac, av),
        b,
        m_eq,
        m_in,
    }
}

fn clarabel(c: &Case) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let m = c.m_eq + c.m_in;
    let p = CscMatrix::new_from_triplets(c.n, c.n, c.p.0.clone(), c.p.1.clone(), c.p.2.clone());
    let a = CscMatrix::new_from_triplets(m, c.n, c.a.0.clone(), c.a.1.clone(), c.a.2.clone());
    let cones = [
        SupportedConeT::ZeroConeT(c.m_eq),
        SupportedConeT::NonnegativeConeT(c.m_in),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    let mut s = DefaultSolver::new(&p, &c.q, &a, &c.b, &cones, settings).unwrap();
    s.solve();
    assert_eq!(s.solution.status, SolverStatus::Solved);
    (
        s.solution.x.clone(),
        s.solution.z.clone(),
        s.solution.s.clone(),
    )
}

#[test]
fn dual_active_set_matches_clarabel_from_perturbed_warm_starts() {
    let mut g = Lcg(7);
    let (mut solved, mut tries) = (0, 0);
    for _ in 0..40 {
        let c = case(&mut g);
        let (x, z, s) = clarabel(&c);
        let act = active_from(&z[c.m_eq..], &s[c.m_eq..]);
        // Warm starts: the true active set, nothing, and the true set with a quarter of
        // the rows flipped.
        let mut flipped = act.clone();
        for f in flipped.iter_mut() {
            if g.next() > 0.5 {
                *f = !*f;
            }
        }
        for warm in [act.clone(), vec![false; c.m_in], flipped] {
            tries += 1;
            let Some(sol) = solve_warm(&c.view(), &warm) else {
                continue;
            };
            solved += 1;
            let dx = x
                .iter()
                .zip(&sol.x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(dx < 1e-6, "step differs from Clarabel's by {dx:e}");
            // Complementarity and dual feasibility of the returned duals.
            for r in c.m_eq..c.m_eq + c.m_in {
                assert!(sol.z[r] >= 0.0 && sol.s[r] >= 0.0);
                assert!(
                    sol.z[r] * sol.s[r] < 1e-8,
                    "row {r}: z {} s {}",
                    sol.z[r],
                    sol.s[r]
                );
            }
        }
    }
    // Every warm start should be solved: the method does not depend on a good guess.
    assert_eq!(solved, tries, "solved {solved} of {tries}");
}

#[test]
fn an_infeasible_qp_is_left_to_clarabel() {
    // x0 = 1 and x0 ≤ 0.5: no point satisfies both; the method must not return one.
    let c = Case {
        n: 2,
        p: (vec![0, 1], vec![0, 1], vec![1.0, 1.0]),
        q: vec![0.0, 0.0],
        a: (vec![0, 1, 2], vec![0, 0, 1], vec![1.0, 1.0, 1.0]),
        b: vec![1.0, 0.5, 1.0],
        m_eq: 1,
        m_in: 2,
    };
    for warm in [vec![false, false], vec![true, false], vec![true, true]] {
        assert!(
            solve_warm(&c.view(), &warm).is_none(),
            "warm start {warm:?}"
        );
    }
}
