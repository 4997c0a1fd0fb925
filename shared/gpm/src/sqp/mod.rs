//! SQP for the GPM NLP over Clarabel QPs, following the recipe of docs/prototype-notes.md:
//! exact Jacobian, exact Lagrangian Hessian made PSD per node block, filter line search
//! (Wächter & Biegler 2006, simplified), elastic mode for infeasible linearisations, a trust
//! bound on t_f. Each QP goes first to the warm-started dual active-set method
//! (src/active_set), then to Clarabel. Pieces: `settings` (knobs), `assembly` (starting point
//! and the QP of an iterate), `qp` (sparse assembly and Clarabel), `filter` (line search);
//! this file is the iteration itself.

pub(crate) mod assembly;
mod filter;
pub(crate) mod qp;
mod settings;

pub use crate::solution::{SolveStats, SolveStatus};
pub use settings::SqpSettings;

use crate::problem::OcpProblem;
use crate::solution::{GpmSolution, IntervalSolution};
use crate::transcription::{Mesh, Transcription};
use clarabel::solver::SolverStatus;
use filter::{Filter, take_duals};
use qp::{CachedQp, QpResult, kkt_fill, qp_ok, solve_qp};
use std::time::Instant;

/// A first guess: a time series of states and optionally controls; t_f is its last time
/// minus its first. Values are interpolated linearly onto the collocation nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Guess {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub u: Option<Vec<Vec<f64>>>,
}

fn interp(t: &[f64], v: &[Vec<f64>], at: f64) -> Vec<f64> {
    if t.len() == 1 || at <= t[0] {
        return v[0].clone();
    }
    let last = t.len() - 1;
    if at >= t[last] {
        return v[last].clone();
    }
    let i = t.partition_point(|&x| x <= at).clamp(1, last);
    let (t0, t1) = (t[i - 1], t[i]);
    let s = if t1 > t0 { (at - t0) / (t1 - t0) } else { 0.0 };
    v[i - 1]
        .iter()
        .zip(&v[i])
        .map(|(a, b)| a + s * (b - a))
        .collect()
}

/// The solver state between iterations.
pub(super) struct Iterate {
    pub(super) z: Vec<f64>,
    /// Multipliers of the defect and end-state rows.
    pub(super) y: Vec<f64>,
    /// Multipliers of all path constraints (node-major), zero where no row was in the QP.
    pub(super) zp: Vec<f64>,
}

/// Solves the problem on the given mesh from the given guess.
pub fn solve<P: OcpProblem>(p: &P, mesh: &Mesh, guess: &Guess, s: &SqpSettings) -> GpmSolution {
    let start = Instant::now();
    let mut tr = Transcription::new(p, mesh);
    tr.set_control_penalty(&s.control_penalty);
    if s.between_per_gap != crate::transcription::BETWEEN_PER_GAP {
        tr.set_between_points(s.between_per_gap);
    }
    let tr = tr;
    let tf_guess = guess.t[guess.t.len() - 1] - guess.t[0];
    let tf_guess = tr.p.tf_bound().clamp(tf_guess);
    let lay = &tr.lay;
    let np = tr.n_path;
    let n_eq_nl = lay.n_defect_rows() + lay.n_quad_rows();
    let mut it = Iterate {
        z: tr.initial_point(guess, tf_guess),
        y: vec![0.0; n_eq_nl],
        zp: vec![0.0; lay.nodes.len() * np],
    };
    let mut stats = SolveStats {
        n_variables: lay.nvar,
        ..Default::default()
    };
    let mut cache: Option<CachedQp> = None;
    // The previous QP's active inequality rows, with the shape they refer to.
    let mut active: Option<std::collections::HashSet<u64>> = None;
    let mut res = tr.residuals(&it.z);
    let theta0 = res.theta_l1();
    let theta_max = 1e4 * theta0.max(1.0);
    let theta_min = 1e-4 * theta0.max(1.0);
    let mut filter = Filter {
        entries: vec![(theta_max, f64::INFINITY)],
    };
    let (gamma_th, gamma_f, delta, s_th, s_f, eta) = (1e-5, 1e-5, 1.0, 1.1, 2.3, 1e-4);
    let mut status = SolveStatus::IterationLimit;
    // The least violation so far and the QP count it was reached at (`STALLED_QPS`).
    let (mut least, mut least_at) = (res.theta_inf(), 0usize);
    while stats.qps < s.max_qps {
        let lins = tr.linearize(&it.z);
        let (qp, path_rows, between_ids) = tr.build_qp(&it, &lins, &res, s, false);
        stats.n_rows = qp.m_eq + qp.m_in;
        if tracing::enabled!(tracing::Level::TRACE) {
            let (dim, nnz, lnz) = kkt_fill(&qp);
            tracing::trace!(
                "kkt: vars {} rows {} (eq {}) dim {dim} nnz(triu) {nnz} nnz(L) {lnz}",
                qp.nvar,
                qp.m_eq + qp.m_in,
                qp.m_eq
            );
        }
        if s.least_squares_multiplier_start
            && s.multiplier_start
            && stats.qps == 0
            && it.y.iter().all(|v| *v == 0.0)
            && let Some(z) = crate::active_set::least_squares_duals(&qp.view())
        {
            take_duals(&mut it, &z, &path_rows, qp.m_eq, 1.0);
            if it.y.iter().any(|v| *v != 0.0) {
                stats.qps += 1;
                stats.active_set_qps += 1;
                continue;
            }
        }
        let tq = Instant::now();
        let mut warm_result = None;
        let ids = tr.ineq_ids(&path_rows, &between_ids);
        if s.active_set_qps
            && let Some(set) = &active
            && ids.len() == qp.m_in
        {
            let act: Vec<bool> = ids.iter().map(|id| set.contains(id)).collect();
            warm_result = crate::active_set::solve_warm(&qp.view(), &act).map(|e| QpResult {
                status: SolverStatus::Solved,
                x: e.x,
                z: e.z,
                s: e.s,
                iterations: 0,
            });
            if warm_result.is_some() {
                stats.active_set_qps += 1;
            } else {
                stats.active_set_rejections += 1;
            }
        }
        let mut r = match warm_result {
            Some(r) => r,
            None => solve_qp(
                &qp,
                &mut cache,
                s.qp_tol,
                s.qp_equilibrate,
                s.reuse_qp,
                &mut stats.qp_rebuilds,
            ),
        };
        stats.qps += 1;
        stats.ipm_iterations += r.iterations;
        // Retries, each on a QP built afresh (no factorisation reuse): a numerical failure
        // (not an infeasibility certificate) once more with 100× the regularisation, then
        // elastic mode; the elastic QP cannot be infeasible, so if it fails it is retried
        // with 100× the regularisation too, unless that was already in use.
        let fresh = |settings: &SqpSettings, elastic: bool, stats: &mut SolveStats| {
            let (q, _, _) = tr.build_qp(&it, &lins, &res, settings, elastic);
            let r = solve_qp(
                &q,
                &mut None,
                s.qp_tol,
                s.qp_equilibrate,
                false,
                &mut stats.qp_rebuilds,
            );
            stats.qps += 1;
            stats.ipm_iterations += r.iterations;
            r
        };
        let regularised = || SqpSettings {
            hessian_reg: s.hessian_reg * 100.0,
            ..s.clone()
        };
        let mut elastic = false;
        let mut more_reg: Option<SqpSettings> = None;
        if !qp_ok(r.status)
            && !matches!(
                r.status,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
            )
            && stats.qps < s.max_qps
        {
            let reg = more_reg.insert(regularised());
            r = fresh(reg, false, &mut stats);
            stats.regularised_retries += 1;
        }
        if !qp_ok(r.status) && stats.qps < s.max_qps {
            r = fresh(more_reg.as_ref().unwrap_or(s), true, &mut stats);
            stats.elastic_qps += 1;
            elastic = true;
            if !qp_ok(r.status) && stats.qps < s.max_qps && more_reg.is_none() {
                r = fresh(&regularised(), true, &mut stats);
                stats.elastic_qps += 1;
                stats.regularised_retries += 1;
            }
        }
        let qp_ms = tq.elapsed().as_secs_f64() * 1e3;
        stats.qp_time_s += qp_ms * 1e-3;
        active = if qp_ok(r.status) && !elastic && ids.len() == qp.m_in {
            let act = crate::active_set::active_from(&r.z[qp.m_eq..], &r.s[qp.m_eq..]);
            Some(
                ids.iter()
                    .zip(&act)
                    .filter(|(_, a)| **a)
                    .map(|(id, _)| *id)
                    .collect(),
            )
        } else {
            None
        };
        if !qp_ok(r.status) {
            status = SolveStatus::SolverFailed {
                reason: format!(
                    "QP {} failed even in elastic mode: {:?}",
                    stats.qps, r.status
                ),
            };
            break;
        }
        if s.multiplier_start && stats.qps <= 2 && it.y.iter().all(|v| *v == 0.0) {
            // Zero multipliers leave the first QP without curvature, so its step is an LP
            // step to the t_f trust bound. Keep only its duals and solve again at the same
            // point with the Hessian they give.
            take_duals(&mut it, &r.z, &path_rows, qp.m_eq, 1.0);
            if it.y.iter().any(|v| *v != 0.0) {
                continue;
            }
        }
        let dz = &r.x[..lay.nvar];
        let step = dz.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        if elastic && step <= 1e-10 && res.theta_inf() > s.violation_tol {
            status = SolveStatus::Infeasible {
                reason: format!(
                    "the elastic QP cannot reduce the constraint violation {:.2e} (scaled) near this point",
                    res.theta_inf()
                ),
            };
            break;
        }
        let phi = tr.objective(&it.z);
        let theta = res.theta_l1();
        let m_dir: f64 = tr
            .objective_gradient(&it.z)
            .iter()
            .zip(dz)
            .map(|(a, b)| a * b)
            .sum();
        // Filter line search, halving.
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha >= 1e-6 {
            let zt: Vec<f64> = it.z.iter().zip(dz).map(|(a, d)| a + alpha * d).collect();
            let rt = tr.residuals(&zt);
            let th = rt.theta_l1();
            let ph = tr.objective(&zt);
            if th.is_finite() && ph.is_finite() && th <= theta_max && filter.acceptable(th, ph) {
                let switching =
                    m_dir < 0.0 && alpha * (-m_dir).powf(s_f) > delta * theta.powf(s_th);
                if theta <= theta_min && switching {
                    if ph <= phi + eta * alpha * m_dir {
                        accepted = Some((zt, rt, false));
                        break;
                    }
                } else if th <= (1.0 - gamma_th) * theta || ph <= phi - gamma_f * theta {
                    accepted = Some((zt, rt, true));
                    break;
                }
            }
            alpha *= 0.5;
        }
        let (zt, rt, augment) = match accepted {
            Some(a) => a,
            None => {
                // No acceptable step: take the full step anyway and restart the filter
                // from it, rather than stalling on a point the QP says is not stationary.
                stats.line_search_failures += 1;
                alpha = 1.0;
                let zt: Vec<f64> = it.z.iter().zip(dz).map(|(a, d)| a + d).collect();
                let rt = tr.residuals(&zt);
                filter.entries = vec![(theta_max.max(10.0 * rt.theta_l1()), f64::INFINITY)];
                (zt, rt, false)
            }
        };
        if augment {
            filter.add((1.0 - gamma_th) * theta, phi - gamma_f * theta);
        }
        take_duals(&mut it, &r.z, &path_rows, qp.m_eq, alpha);
        let dt = dz[lay.t].abs();
        let tnow = it.z[lay.t];
        it.z = zt;
        res = rt;
        let viol = res.theta_inf();
        if s.verbose {
            // Largest step per component kind (states then controls), for diagnosis.
            let (n, m) = (lay.n, lay.m);
            let mut kind = vec![0.0f64; n + m];
            for node in 0..lay.nodes.len() {
                let (j, k) = lay.nodes[node];
                let b = lay.x(j, k);
                for c in 0..n + m {
                    kind[c] = kind[c].max(dz[b + c].abs());
                }
            }
            tracing::debug!(
                "step by component: {}",
                kind.iter()
                    .map(|v| format!("{v:.1e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
            tracing::debug!(
                "qp {:3} {:6.1} ms rebuilds {:2} ipm {:3} t_f {:.6} Δt {:+.2e} θ∞ {:.2e} |Δ|∞ {:.2e} α {:.4}{}",
                stats.qps,
                qp_ms,
                stats.qp_rebuilds,
                r.iterations,
                it.z[lay.t] * tr.ts,
                dz[lay.t] * tr.ts,
                viol,
                dz.iter().fold(0.0f64, |a, b| a.max(b.abs())),
                alpha,
                if elastic { " elastic" } else { "" }
            );
        }
        let phi_new = tr.objective(&it.z);
        if !elastic
            && alpha == 1.0
            && viol <= s.violation_tol
            && dt <= s.step_tol * tnow.abs().max(1e-300)
            && m_dir.abs() <= s.step_tol * phi_new.abs().max(1.0)
        {
            status = SolveStatus::Converged;
            break;
        }
        // A violation within the tolerance counts as progress, and ends the rule.
        if viol < (1.0 - STALL_DECREASE) * least || viol <= s.violation_tol {
            (least, least_at) = (viol, stats.qps);
        }
        if least > s.violation_tol && stats.qps - least_at >= STALLED_QPS {
            // Not shown to be infeasible (docs/specification.md): the SQP gave up.
            status = SolveStatus::SolverFailed {
                reason: format!(
                    "the SQP gave up: its constraint violation did not fall 1 % below {least:.2e} (scaled) in {STALLED_QPS} QPs"
                ),
            };
            break;
        }
    }
    stats.final_violation = res.theta_inf();
    stats.time_s = start.elapsed().as_secs_f64();
    extract(&tr, &it.z, status, stats)
}

/// The SQP gives up when its constraint violation, never yet within the tolerance, has not
/// fallen by `STALL_DECREASE` below the least so far in `STALLED_QPS` QPs (counted as
/// `max_qps` counts them, retries included; decision 0030: on the 38 legs × 5 guesses of
/// `--bench guesses -- --per-class 5` the SQPs that converged went at most 65 QPs without
/// such a fall, those that did not 141–150, i.e. to the limit, at up to 28 s each on a real
/// mesh).
const STALLED_QPS: usize = 100;
const STALL_DECREASE: f64 = 0.01;

pub(crate) fn extract<P: OcpProblem>(
    tr: &Transcription<P>,
    z: &[f64],
    status: SolveStatus,
    stats: SolveStats,
) -> GpmSolution {
    let lay = &tr.lay;
    let (n, m) = (lay.n, lay.m);
    let tf = z[lay.t] * tr.ts;
    let sx = |at: usize| -> Vec<f64> { (0..n).map(|i| z[at + i] * tr.sx[i]).collect() };
    let intervals = lay
        .ivs
        .iter()
        .enumerate()
        .map(|(j, iv)| IntervalSolution {
            t0: lay.start[j] * tf,
            t1: (lay.start[j] + lay.frac[j]) * tf,
            lg: iv.clone(),
            x: (0..=iv.n).map(|k| sx(lay.x(j, k))).collect(),
            u: (1..=iv.n)
                .map(|k| (0..m).map(|i| z[lay.u(j, k) + i] * tr.su[i]).collect())
                .collect(),
            x_end: sx(lay.x_end(j)),
        })
        .collect();
    GpmSolution {
        t_f: tf,
        intervals,
        x_final: sx(lay.xf),
        status,
        stats,
    }
}

impl<'a, P: OcpProblem> Transcription<'a, P> {
    /// The Jacobian the QPs use, as (row, column, value) triplets over the defect and
    /// end-state rows followed by every path row (node-major), for derivative checks.
    pub fn constraint_jacobian(&self, z: &[f64]) -> Vec<(usize, usize, f64)> {
        let n_eq = self.lay.n_defect_rows() + self.lay.n_quad_rows();
        let it = Iterate {
            z: z.to_vec(),
            y: vec![0.0; n_eq],
            zp: vec![0.0; self.lay.nodes.len() * self.n_path],
        };
        let lins = self.linearize(z);
        let mut res = self.residuals(z);
        // Mark every path row violated so that none is dropped.
        for g in &mut res.path {
            *g = -1.0;
        }
        let (qp, path_rows, _) = self.build_qp(&it, &lins, &res, &SqpSettings::default(), false);
        let mut out = Vec::new();
        for ((&r, &c), &v) in qp.a.r.iter().zip(&qp.a.c).zip(&qp.a.v) {
            if r < n_eq {
                out.push((r, c, v));
            } else if r >= qp.m_eq && r - qp.m_eq < path_rows.len() {
                out.push((n_eq + path_rows[r - qp.m_eq], c, -v));
            }
        }
        out
    }
}
