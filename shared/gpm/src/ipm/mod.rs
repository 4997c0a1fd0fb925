//! A primal–dual interior-point method on the GPM NLP itself, after the design of IPOPT
//! (Wächter & Biegler 2006), simplified: a log barrier on the variables' bounds and on
//! slacks of the inequality rows (path constraints at every node, the polynomials' bounds at
//! every point between the nodes unless `SqpSettings::between_margin` < 0), Newton steps on
//! the perturbed KKT conditions with the exact Lagrangian Hessian, inertia correction by a
//! diagonal shift, fraction-to-boundary rule, filter line search, Mehrotra's
//! predictor–corrector with the barrier it predicts (`step`) on top of Fiacco–McCormick
//! barrier updates. One sparse LDLᵀ factorisation per iteration (`kkt`), on a pattern fixed for the
//! whole solve so that the fill-reducing ordering is computed once. No restoration phase: an
//! iteration whose line search fails (`line_search`) is solved again with a larger shift of
//! the Hessian (`RETRY_SHIFTS`); when that fails too the solve ends as `SolverFailed`, and the
//! caller may try again (`aircraft_leg::LegOptions::solve_mesh`: at a fixed duration, then
//! the SQP).

mod kkt;
mod line_search;
mod step;

use crate::problem::OcpProblem;
use crate::solution::{GpmSolution, SolveStats, SolveStatus};
use crate::sqp::assembly::ConstraintRows;
use crate::sqp::{Guess, SqpSettings, extract};
use crate::transcription::{BETWEEN_PER_GAP, Mesh, NodeLin, Transcription};
use kkt::Kkt;
use line_search::{Acceptance, Search, barrier, tf_cap, theta};
use std::time::Instant;

/// Knobs of the interior-point method (the SQP's settings give the problem's: control
/// penalty, points between the nodes, violation tolerance).
#[derive(Debug, Clone)]
pub struct IpmSettings {
    pub max_iterations: usize,
    /// Convergence: scaled dual infeasibility and complementarity at most this (10⁻⁶, IPOPT's
    /// acceptable level: against 10⁻⁷ the 128 CI legs took 4 % fewer iterations and their t_f
    /// moved by at most 0.0065 %; decision 0028). The violation's tolerance is the SQP
    /// settings' `violation_tol`.
    pub tol: f64,
    /// The first barrier parameter.
    pub mu_init: f64,
    /// Mehrotra's predictor–corrector with the barrier it predicts (`step`), at least the
    /// monotone rule's decrease; false: the monotone (Fiacco–McCormick) rule alone.
    pub adaptive_mu: bool,
}

impl Default for IpmSettings {
    fn default() -> Self {
        IpmSettings {
            max_iterations: 300,
            tol: 1e-6,
            mu_init: 0.1,
            adaptive_mu: true,
        }
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// A variable's finite, non-degenerate bounds (fixed variables are equality rows).
#[derive(Clone, Copy)]
struct VarBound {
    lo: Option<f64>,
    hi: Option<f64>,
}

/// The rows and values of the NLP at one point.
struct Point {
    lins: Vec<NodeLin>,
    rows: ConstraintRows,
    grad: Vec<f64>,
    f: f64,
}

impl<P: OcpProblem> Transcription<'_, P> {
    /// The NLP at z; `between`: with the rows between the nodes.
    fn ipm_point(&self, z: &[f64], between: bool) -> Point {
        let lins = self.linearize(z);
        let res = self.residuals(z);
        // Every path row and every point between the nodes (or none): the row set, hence
        // the KKT pattern, stays the same for the whole solve.
        let margin = if between { f64::INFINITY } else { -1.0 };
        let rows = self.constraint_rows(z, &lins, &res, margin, None, true);
        Point {
            grad: self.objective_gradient(z),
            f: self.objective(z),
            lins,
            rows,
        }
    }

    /// Equality values c(z) and inequality values r(z) at a trial point z + αΔ, the
    /// nonlinear rows evaluated afresh and the linear ones moved along `a_dz` (= AΔ).
    fn ipm_trial_rows(
        &self,
        z: &[f64],
        at: &Point,
        a_dz: &[f64],
        alpha: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let res = self.residuals(z);
        let rows = &at.rows;
        let n_eq_nl = self.lay.n_defect_rows() + self.lay.n_quad_rows();
        let c: Vec<f64> = (0..rows.m_eq)
            .map(|r| {
                if r < n_eq_nl {
                    res.eq[r]
                } else {
                    -rows.b[r] + alpha * a_dz[r]
                }
            })
            .collect();
        let np = rows.path_rows.len();
        let r: Vec<f64> = (0..rows.b.len() - rows.m_eq)
            .map(|k| {
                if k < np {
                    res.path[rows.path_rows[k]]
                } else {
                    // −∇rᵀΔ is the row's A entry: r(z + αΔ) = r(z) − α(AΔ).
                    rows.b[rows.m_eq + k] - alpha * a_dz[rows.m_eq + k]
                }
            })
            .collect();
        (c, r)
    }
}

/// The least shifts δ_w of W with which an iteration is solved again after its line search
/// found no acceptable point, in turn (each at least 10× the last shift used).
const RETRY_SHIFTS: [f64; 4] = [1e-2, 1.0, 1e2, 1e4];

/// Solves the problem on the given mesh from the given guess by the interior-point method.
pub fn solve_ipm<P: OcpProblem>(
    p: &P,
    mesh: &Mesh,
    guess: &Guess,
    s: &SqpSettings,
    o: &IpmSettings,
) -> GpmSolution {
    let start = Instant::now();
    let mut tr = Transcription::new(p, mesh);
    tr.set_control_penalty(&s.control_penalty);
    if s.between_per_gap != BETWEEN_PER_GAP {
        tr.set_between_points(s.between_per_gap);
    }
    let tr = tr;
    let lay = &tr.lay;
    let nvar = lay.nvar;
    let np = tr.n_path;
    let tf_guess =
        tr.p.tf_bound()
            .clamp(guess.t[guess.t.len() - 1] - guess.t[0]);
    let mut z = tr.initial_point(guess, tf_guess);
    let bounds: Vec<VarBound> = tr
        .bounds
        .iter()
        .map(|b| {
            if b.lo == b.hi {
                VarBound { lo: None, hi: None }
            } else {
                VarBound {
                    lo: b.lo.is_finite().then_some(b.lo),
                    hi: b.hi.is_finite().then_some(b.hi),
                }
            }
        })
        .collect();
    // Strictly inside the bounds (IPOPT's bound push).
    for (v, b) in z.iter_mut().zip(&bounds) {
        let range = match (b.lo, b.hi) {
            (Some(l), Some(h)) => h - l,
            _ => f64::INFINITY,
        };
        if let Some(l) = b.lo {
            *v = v.max(l + (1e-2 * l.abs().max(1.0)).min(1e-2 * range));
        }
        if let Some(h) = b.hi {
            *v = v.min(h - (1e-2 * h.abs().max(1.0)).min(1e-2 * range));
        }
    }
    let mut stats = SolveStats {
        n_variables: nvar,
        ..Default::default()
    };
    let between = s.between_margin >= 0.0;
    let mut at = tr.ipm_point(&z, between);
    let m_eq = at.rows.m_eq;
    let m_in = at.rows.b.len() - m_eq;
    stats.n_rows = m_eq + m_in;
    let mut sl: Vec<f64> = at.rows.b[m_eq..]
        .iter()
        .map(|&r| r.max(1e-2 * r.abs().max(1.0)))
        .collect();
    let mut y = vec![0.0; m_eq];
    let mut lam = vec![1.0; m_in];
    let mut zl: Vec<f64> = bounds
        .iter()
        .map(|b| if b.lo.is_some() { 1.0 } else { 0.0 })
        .collect();
    let mut zu: Vec<f64> = bounds
        .iter()
        .map(|b| if b.hi.is_some() { 1.0 } else { 0.0 })
        .collect();
    let mut mu = o.mu_init;
    let mu_min = o.tol / 10.0;
    let mut filter: Vec<(f64, f64)> = Vec::new();
    let mut kkt: Option<Kkt> = None;
    let mut delta_w_last = 0.0f64;
    // Retries of this iteration with a larger shift after a failed line search.
    let (mut retries, mut dw_min) = (0usize, 0.0f64);
    let mut retried_w = None;
    let c0: Vec<f64> = at.rows.b[..m_eq].iter().map(|x| -x).collect();
    let theta0 = theta(&c0, &at.rows.b[m_eq..], &sl);
    let theta_max = 1e4 * theta0.max(1.0);
    let theta_min = 1e-4 * theta0.max(1.0);
    let mut status = SolveStatus::IterationLimit;
    for _ in 0..o.max_iterations {
        stats.qps += 1;
        let rows = &at.rows;
        let c: Vec<f64> = rows.b[..m_eq].iter().map(|x| -x).collect();
        let r_in = &rows.b[m_eq..];
        // Aᵀ(y, λ), the constraints' part of the Lagrangian's gradient (A_in = −∇r).
        let a_t_mult = {
            let mut full = vec![0.0; m_eq + m_in];
            full[..m_eq].copy_from_slice(&y);
            full[m_eq..].copy_from_slice(&lam);
            rows.a.mul_t(&full, nvar)
        };
        // Dual infeasibility ∇f + Aᵀ(y, λ) − z_L + z_U.
        let rd: Vec<f64> = (0..nvar)
            .map(|v| at.grad[v] + a_t_mult[v] - zl[v] + zu[v])
            .collect();
        let primal = norm_inf(&c).max(
            r_in.iter()
                .zip(&sl)
                .fold(0.0f64, |a, (r, s)| a.max((r - s).abs())),
        );
        let n_mult = (m_eq + m_in + 2 * nvar) as f64;
        let s_max = 100.0;
        let mult_sum: f64 = y
            .iter()
            .chain(&lam)
            .chain(&zl)
            .chain(&zu)
            .map(|x| x.abs())
            .sum();
        let sd = (mult_sum / n_mult).max(s_max) / s_max;
        let compl = |mu: f64| -> f64 {
            let mut e = sl
                .iter()
                .zip(&lam)
                .fold(0.0f64, |a, (s, l)| a.max((s * l - mu).abs()));
            for (i, (zv, bd)) in z.iter().zip(&bounds).enumerate() {
                if let Some(l) = bd.lo {
                    e = e.max(((zv - l) * zl[i] - mu).abs());
                }
                if let Some(h) = bd.hi {
                    e = e.max(((h - zv) * zu[i] - mu).abs());
                }
            }
            e
        };
        let dual = norm_inf(&rd) / sd;
        if primal <= s.violation_tol && dual <= o.tol && compl(0.0) / sd <= o.tol {
            status = SolveStatus::Converged;
            break;
        }
        // A smaller barrier once the barrier problem is solved well enough.
        while mu > mu_min && primal.max(dual).max(compl(mu) / sd) <= 10.0 * mu {
            mu = mu_min.max((0.2 * mu).min(mu.powf(1.5)));
            filter.clear();
        }
        // The Newton system.
        // A retried iteration is at the same point with the same multipliers: its W too.
        let w = retried_w.take().unwrap_or_else(|| {
            let mut zp = vec![0.0; lay.nodes.len() * np];
            for (k, &gi) in rows.path_rows.iter().enumerate() {
                zp[gi] = lam[k];
            }
            tr.lagrangian_hessian(&z, &y, &zp, &at.lins, None, 0.0)
        });
        let sigma_z: Vec<f64> = (0..nvar)
            .map(|v| {
                let b = bounds[v];
                b.lo.map_or(0.0, |l| zl[v] / (z[v] - l)) + b.hi.map_or(0.0, |h| zu[v] / (h - z[v]))
            })
            .collect();
        let inv_sigma: Vec<f64> = sl.iter().zip(&lam).map(|(s, l)| s / l).collect();
        let k = kkt.get_or_insert_with(|| Kkt::new(nvar, m_eq, m_in, &w, &rows.a));
        let pairs = step::Pairs {
            bounds: &bounds,
            z: &z,
            zl: &zl,
            zu: &zu,
            sl: &sl,
            lam: &lam,
            m_eq,
        };
        let minus_grad: Vec<f64> = (0..nvar).map(|v| -(at.grad[v] + a_t_mult[v])).collect();
        let rhs_for = |t: &step::Targets| pairs.rhs(&minus_grad, &rows.b[..m_eq], r_in, t);
        let t_qp = Instant::now();
        let newton = kkt::Newton {
            w: &w,
            a: &rows.a,
            sigma_z: &sigma_z,
            inv_sigma: &inv_sigma,
        };
        // The barrier problem's Newton step, or with the adaptive barrier the affine-scaling
        // predictor first (the same factorisation serves every solve of an iteration).
        let first = if o.adaptive_mu {
            step::Targets::uniform(0.0, nvar, m_in)
        } else {
            step::Targets::uniform(mu, nvar, m_in)
        };
        let Some((sol, dw)) = k.solve(&newton, &rhs_for(&first), delta_w_last, dw_min) else {
            status = SolveStatus::SolverFailed {
                reason: "the KKT matrix could not be factorised with the right inertia".into(),
            };
            break;
        };
        let mut d = pairs.direction(sol, &first);
        let mut targets = first;
        if o.adaptive_mu {
            let target = mu_min.max(pairs.adaptive_mu(&d, primal.max(dual)));
            if target < mu {
                mu = target;
                filter.clear();
            }
            // Mehrotra's corrector or the plain Newton step at the new μ, whichever the
            // bounds let go further (the corrector alone: more iterations on 6 of the
            // article's 8 legs, 670 instead of 448 in all).
            let tau = (1.0 - mu).max(0.99);
            let reach = |d: &step::Direction| {
                let (p, q) = pairs.reach(d, tau);
                p * q
            };
            let plain_t = step::Targets::uniform(mu, nvar, m_in);
            let corr_t = step::Targets::corrected(mu, &d, m_eq);
            let plain = k
                .resolve(&newton, &rhs_for(&plain_t))
                .map(|x| pairs.direction(x, &plain_t));
            // A plain step the bounds let go all the way is kept whatever the corrector's.
            let full = plain.as_ref().is_some_and(|p| reach(p) >= 1.0);
            let corr = if full {
                None
            } else {
                k.resolve(&newton, &rhs_for(&corr_t))
                    .map(|x| pairs.direction(x, &corr_t))
            };
            (d, targets) = match (plain, corr) {
                (Some(p), Some(c)) if reach(&c) > reach(&p) => (c, corr_t),
                (Some(p), _) => (p, plain_t),
                (None, Some(c)) => (c, corr_t),
                (None, None) => {
                    status = SolveStatus::SolverFailed {
                        reason: "the Newton step is not finite".into(),
                    };
                    break;
                }
            };
        }
        stats.qp_time_s += t_qp.elapsed().as_secs_f64();
        // A retry's shift is not what the inertia needed: the next iteration starts from the
        // shift before it, not from a third of the retry's (up to 3·10³ after the last one).
        if dw_min == 0.0 {
            if dw > 0.0 {
                stats.regularised_retries += 1;
            }
            delta_w_last = dw;
        }
        let (dz, ds) = (&d.sol[..nvar], &d.ds);
        let tau = (1.0 - mu).max(0.99);
        let (reach_p, alpha_dual) = pairs.reach(&d, tau);
        let alpha_max = reach_p.min(tf_cap(&z, dz, lay.t, s.tf_trust));
        // Filter line search on (θ, φ_μ).
        let th = theta(&c, r_in, &sl);
        let phi = barrier(&bounds, at.f, &z, &sl, mu);
        let mut dphi: f64 = at.grad.iter().zip(dz).map(|(g, d)| g * d).sum::<f64>()
            - mu * ds.iter().zip(&sl).map(|(d, s)| d / s).sum::<f64>();
        for v in 0..nvar {
            if let Some(l) = bounds[v].lo {
                dphi -= mu * dz[v] / (z[v] - l);
            }
            if let Some(h) = bounds[v].hi {
                dphi += mu * dz[v] / (h - z[v]);
            }
        }
        let test = Acceptance {
            th,
            phi,
            dphi,
            theta_min,
            theta_max,
        };
        let search = Search {
            at: &at,
            bounds: &bounds,
            pairs: &pairs,
            c: &c,
            r_in,
            mu,
            t: lay.t,
            tf_trust: s.tf_trust,
            tau,
        };
        let accepted = search.run(
            &tr,
            &d,
            alpha_max,
            &test,
            &mut filter,
            &mut stats,
            |b_eq, r| {
                let rhs = pairs.rhs(&minus_grad, b_eq, r, &targets);
                k.resolve(&newton, &rhs)
                    .map(|x| pairs.direction(x, &targets))
            },
        );
        let Some(accepted) = accepted else {
            // No acceptable point along the step: a step that large has left the region
            // where the constraints' linearisation holds. Solve the iteration again with W
            // shifted further, which shortens the step towards the least-norm correction of
            // the constraints (IPOPT would start its restoration phase here).
            if let Some(&m) = RETRY_SHIFTS.get(retries) {
                retries += 1;
                stats.line_search_retries += 1;
                dw_min = m.max(10.0 * dw);
                tracing::debug!(
                    "ipm {:>3}: no acceptable step (violation {primal:.2e}); again with δw ≥ {dw_min:.1e}",
                    stats.qps
                );
                retried_w = Some(w);
                continue;
            }
            status = SolveStatus::SolverFailed {
                reason: format!(
                    "the interior-point line search found no acceptable step (violation {primal:.2e}, μ {mu:.1e})"
                ),
            };
            break;
        };
        let alpha = accepted.alpha;
        let (alpha_dual, d) = match accepted.corrected {
            Some((dc, dual_c)) => (dual_c, dc),
            None => (alpha_dual, d),
        };
        tracing::debug!(
            "ipm {:>3}: μ {:.1e} violation {:.2e} dual {:.2e} compl {:.2e} α {:.2e}/{:.2e} (max {:.2e}) δw {:.1e} t_f {:.4}",
            stats.qps,
            mu,
            primal,
            dual,
            compl(mu) / sd,
            alpha,
            alpha_dual,
            alpha_max,
            dw,
            z[lay.t] * tr.ts
        );
        let (dy, dl) = (&d.sol[nvar..nvar + m_eq], &d.sol[nvar + m_eq..]);
        let (dzl, dzu) = (&d.dzl, &d.dzu);
        (retries, dw_min) = (0, 0.0);
        z = accepted.z;
        sl = accepted.s;
        for (a, d) in y.iter_mut().zip(dy) {
            *a += alpha * d;
        }
        for (a, d) in lam.iter_mut().zip(dl) {
            *a += alpha_dual * d;
        }
        for v in 0..nvar {
            zl[v] += alpha_dual * dzl[v];
            zu[v] += alpha_dual * dzu[v];
            // Keep the bound multipliers within a factor of the central path (IPOPT's κ_Σ).
            if let Some(l) = bounds[v].lo {
                let g = z[v] - l;
                zl[v] = zl[v].clamp(mu / (1e10 * g), 1e10 * mu / g);
            }
            if let Some(h) = bounds[v].hi {
                let g = h - z[v];
                zu[v] = zu[v].clamp(mu / (1e10 * g), 1e10 * mu / g);
            }
        }
        for i in 0..m_in {
            lam[i] = lam[i].clamp(mu / (1e10 * sl[i]), 1e10 * mu / sl[i]);
        }
        at = tr.ipm_point(&z, between);
    }
    stats.ipm_iterations = kkt.as_ref().map_or(0, |k| k.factorisations);
    let res = tr.residuals(&z);
    stats.final_violation = res.theta_inf();
    stats.time_s = start.elapsed().as_secs_f64();
    extract(&tr, &z, status, stats)
}
