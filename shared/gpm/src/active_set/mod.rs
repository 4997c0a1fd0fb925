//! The SQP's QPs warm-started from the previous QP's active set, by a dual active-set method
//! (Goldfarb–Idnani). The KKT matrix of the equality rows and the previous active rows is
//! factorised (sparse LDLᵀ, regularised quasi-definite); rows that later join or leave the
//! working set are handled through a small dense Schur complement, so each change costs one
//! solve with that factor instead of a factorisation, and past 60 changes the working set is
//! factorised afresh. Rows are added one at a time with the ratio test on the working
//! multipliers, and a row found to depend on the working set only by a pure dual step, so
//! the set stays independent when the warm start is — what the degenerate active sets of
//! these QPs need (bounds on every node of an interval together with the end-state row, or
//! a state at its bound on every node beside a rate bound on its derivative). A warm start
//! that is itself dependent is not detected; the acceptance test below certifies the result
//! regardless.
//!
//! A result is accepted only if, re-solved on its final working set and refined against the
//! exact KKT matrix, it satisfies the KKT conditions of the full QP to Clarabel's tolerance —
//! every equality and working row met, every other row feasible, every working multiplier
//! ≥ 0, stationarity. The QP is strictly convex (P ≻ 0 by the Hessian regularisation), so
//! that is its unique solution, the one Clarabel would return; anything else (too many
//! changes, a singular Schur complement, an infeasible QP) falls back to Clarabel.
//!
//! Pieces: `kkt` (the factorised matrix and the rows), `working_set` (changes through the
//! Schur complement); this file holds the method and its acceptance test.

mod kkt;
#[cfg(test)]
mod tests;
mod working_set;

use kkt::{Rows, p_times};
use working_set::WorkingSet;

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
/// inactive), in Clarabel's convention PΔ + q + Aᵀz = 0.
pub(crate) struct WarmSolution {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    /// Slacks b − AΔ of the rows outside the working set (0 on equality and working rows).
    pub s: Vec<f64>,
}

/// Tolerances of the acceptance test, in the QP's scaled units.
pub(super) const FEAS_TOL: f64 = 1e-7;
pub(super) const DUAL_TOL: f64 = 1e-9;
/// Dual-block regularisation of the quasi-definite KKT matrix; removed again by iterative
/// refinement against the exact conditions (`REFINE_STEPS` at most).
pub(super) const DUAL_REG: f64 = 1e-8;
pub(super) const REFINE_STEPS: usize = 3;
/// Working-set changes before the method gives up (Clarabel then solves the QP): 1500, was
/// 300 before the rows between the nodes, whose degenerate sets need more (decision 0019).
pub(super) const MAX_CHANGES: usize = 1500;
/// Violated rows plus negative multipliers at the warm start above which the QP is left to
/// Clarabel at once: the method needs about 1–1.4 changes per such row (measured on the
/// article's legs), each a solve with the factor, and above ~250 an interior-point solve
/// is cheaper.
pub(super) const MAX_START_DEFECTS: usize = 200;
/// Schur-complement size at which the working set is factorised afresh.
pub(super) const MAX_SCHUR: usize = 60;

/// A diagnostic of the method, as a `tracing` event (`RUST_LOG=uavmp_gpm::active_set=trace`).
pub(super) fn diag(msg: &str) {
    tracing::trace!("active set: {msg}");
}

/// `v`, or None with the reason in the verbose trace.
pub(super) fn or_say<T>(v: Option<T>, why: &str) -> Option<T> {
    if v.is_none() {
        diag(why);
    }
    v
}

pub(super) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

/// Rows (inequality indices) that a primal–dual point says are active: z > s.
pub(crate) fn active_from(z_in: &[f64], s_in: &[f64]) -> Vec<bool> {
    z_in.iter().zip(s_in).map(|(z, s)| z > s).collect()
}

/// Solves the QP from the active-set guess `active` (length m_in), or returns None when the
/// dual method gives up or its result fails the acceptance test.
pub(crate) fn solve_warm(qp: &QpView, active: &[bool]) -> Option<WarmSolution> {
    let m = qp.m_eq + qp.m_in;
    let rows = Rows::new(qp);
    let tol = |r: usize| FEAS_TOL * (1.0 + qp.b[r].abs());
    let in_set: Vec<bool> = (0..m).map(|r| r < qp.m_eq || active[r - qp.m_eq]).collect();
    let mut ws = or_say(
        WorkingSet::new(qp, &rows, in_set),
        "warm start not factorised",
    )?;
    let mut changes = 0usize;
    let (mut x, mut z) = or_say(ws.solution(), "warm start not solved")?;
    let violated = (qp.m_eq..m)
        .filter(|&r| !ws.in_set[r] && rows.dot(r, &x) - qp.b[r] > tol(r))
        .count();
    let negative = (qp.m_eq..m).filter(|&r| ws.in_set[r] && z[r] < 0.0).count();
    diag(&format!(
        "start: {} working rows, {violated} violated, {negative} negative multipliers",
        ws.in_set.iter().filter(|v| **v).count() - qp.m_eq,
    ));
    if violated + negative > MAX_START_DEFECTS {
        return None;
    }
    // A dual-feasible start: drop working rows with negative multipliers, most negative
    // first, until none is left.
    loop {
        let worst = (qp.m_eq..m)
            .filter(|&r| ws.in_set[r] && z[r] < 0.0)
            .min_by(|&i, &j| z[i].total_cmp(&z[j]));
        let Some(r) = worst else { break };
        if changes >= MAX_CHANGES {
            diag("too many changes while dropping negative multipliers");
            return None;
        }
        ws.drop_row(r);
        changes += 1;
        if ws.changes.len() > MAX_SCHUR {
            ws = refactorised(ws)?;
        }
        (x, z) = or_say(ws.solution(), "singular Schur complement")?;
    }
    // Goldfarb–Idnani: add the most violated row; partial steps drop blocking rows.
    loop {
        if ws.changes.len() > MAX_SCHUR {
            ws = refactorised(ws)?;
            (x, z) = or_say(ws.solution(), "refactorised working set not solved")?;
        }
        let pick = (qp.m_eq..m)
            .filter(|&r| !ws.in_set[r])
            .map(|r| (r, rows.dot(r, &x) - qp.b[r]))
            .filter(|&(r, v)| v > tol(r))
            // Most violated in distance: violation over the row's norm.
            .max_by(|a, b| (a.1 / rows.norm(a.0)).total_cmp(&(b.1 / rows.norm(b.0))));
        let Some((p, _)) = pick else { break };
        let mut kinv_ap = ws.kinv_row(p);
        loop {
            if changes >= MAX_CHANGES {
                diag(&format!("more than {MAX_CHANGES} working-set changes"));
                return None;
            }
            if ws.changes.len() > MAX_SCHUR {
                ws = refactorised(ws)?;
                kinv_ap = ws.kinv_row(p);
            }
            let (dx, dz) = or_say(ws.direction(&kinv_ap), "singular Schur complement")?;
            let curvature = -rows.dot(p, &dx);
            let viol = rows.dot(p, &x) - qp.b[p];
            // A row in the span of the working rows has dx = 0 exactly; through the
            // regularised factor (−δ on the multiplier block) dx is O(δ‖dz‖).
            let dependent = norm_inf(&dx) <= 100.0 * DUAL_REG * norm_inf(&dz).max(1.0);
            let t_full = if dependent {
                f64::INFINITY
            } else {
                viol / curvature
            };
            let dz_floor = -1e-12 * norm_inf(&dz);
            let block = (qp.m_eq..m)
                .filter(|&r| ws.in_set[r] && dz[r] < dz_floor)
                .map(|r| (r, z[r].max(0.0) / -dz[r]))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let t_part = block.map_or(f64::INFINITY, |b| b.1);
            if !t_full.is_finite() && !t_part.is_finite() {
                diag(&format!("row {p} cannot be satisfied: QP infeasible"));
                return None;
            }
            let t = t_full.min(t_part);
            if !dependent {
                for (a, b) in x.iter_mut().zip(&dx) {
                    *a += t * b;
                }
            }
            for (a, b) in z.iter_mut().zip(&dz) {
                *a += t * b;
            }
            changes += 1;
            if t_part < t_full {
                let (j, _) = block.unwrap();
                z[j] = 0.0;
                ws.drop_row(j);
            } else {
                ws.add_row(p, kinv_ap);
                break;
            }
        }
        (x, z) = or_say(ws.solution(), "singular Schur complement")?;
    }
    let (x, mut z) = or_say(ws.refined_solution(), "final working set not solved")?;
    let (x, s) = accept(qp, &rows, &ws.in_set, x, &mut z)?;
    diag(&format!("solved with {changes} working-set changes"));
    Some(WarmSolution { x, z, s })
}

/// The working set factorised afresh (the Schur complement emptied). If QDLDL had to fix
/// a pivot, the factor is not trusted (seen when the set drifted far from the warm start:
/// wrong inertia, non-finite solutions) and None is returned.
fn refactorised(ws: WorkingSet) -> Option<WorkingSet> {
    let fresh = or_say(
        WorkingSet::new(ws.qp, ws.rows, ws.in_set.clone()),
        "refactorisation failed",
    )?;
    if fresh.kkt.f.regularize_count() > 0 {
        diag("refactorised working set needed pivots fixed");
        return None;
    }
    Some(fresh)
}

/// The acceptance test: the full QP's KKT conditions at (x, z) with working set `in_set`.
/// Returns x and the slacks; clips tiny negative working multipliers to 0.
fn accept(
    qp: &QpView,
    rows: &Rows,
    in_set: &[bool],
    x: Vec<f64>,
    z: &mut [f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = qp.m_eq + qp.m_in;
    if !x.iter().chain(z.iter()).all(|v| v.is_finite()) {
        diag("not finite");
        return None;
    }
    let zmax = norm_inf(z).max(1.0);
    let mut s = vec![0.0; m];
    for r in 0..m {
        let ax = rows.dot(r, &x);
        let tol = FEAS_TOL * (1.0 + qp.b[r].abs());
        if in_set[r] {
            if (ax - qp.b[r]).abs() > tol {
                diag(&format!("working row {r} residual {:e}", ax - qp.b[r]));
                return None;
            }
            if r >= qp.m_eq {
                if z[r] < -DUAL_TOL * zmax {
                    diag(&format!("row {r} multiplier {:e}", z[r]));
                    return None;
                }
                z[r] = z[r].max(0.0);
            }
        } else if ax > qp.b[r] + tol {
            diag(&format!("row {r} violated by {:e}", ax - qp.b[r]));
            return None;
        } else {
            z[r] = 0.0;
            s[r] = (qp.b[r] - ax).max(0.0);
        }
    }
    let mut g = p_times(qp, &x);
    for (r, zr) in z.iter().enumerate() {
        for &(c, a) in &rows.rows[r] {
            g[c] += a * zr;
        }
    }
    let stat = g
        .iter()
        .zip(qp.q)
        .map(|(g, q)| (g + q).abs())
        .fold(0.0, f64::max);
    if stat > FEAS_TOL * (1.0 + norm_inf(qp.q)) {
        diag(&format!("stationarity residual {stat:e}"));
        return None;
    }
    Some((x, s))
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
    let rows = Rows::new(&view);
    let in_set: Vec<bool> = (0..qp.m_eq + qp.m_in).map(|r| r < qp.m_eq).collect();
    let mut ws = WorkingSet::new(&view, &rows, in_set)?;
    ws.refined_solution().map(|(_, z)| z)
}
