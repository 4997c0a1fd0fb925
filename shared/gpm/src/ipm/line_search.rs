//! The interior point's filter line search (after Wächter & Biegler 2006, as in IPOPT): trial
//! points along a step, the filter and the switching condition that accept one, and
//! second-order corrections when the full step makes the constraints worse.

use super::step::{Direction, Pairs};
use super::{Point, VarBound};
use crate::problem::OcpProblem;
use crate::solution::SolveStats;
use crate::transcription::Transcription;

/// Second-order corrections tried per iteration at most (IPOPT's p_max).
const SOC_MAX: usize = 4;
/// A further correction is tried only while each reduces the violation by this factor.
const SOC_KAPPA: f64 = 0.99;

/// The constraint violation θ = ‖c‖₁ + ‖r − s‖₁ (equality values, inequality values less
/// their slacks).
pub(super) fn theta(c: &[f64], r: &[f64], sl: &[f64]) -> f64 {
    c.iter().map(|x| x.abs()).sum::<f64>()
        + r.iter().zip(sl).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

/// The barrier function φ_μ: the objective f less μ × the logarithms of every slack and
/// every distance to a variable's bound.
pub(super) fn barrier(bounds: &[VarBound], f: f64, z: &[f64], sl: &[f64], mu: f64) -> f64 {
    let mut phi = f - mu * sl.iter().map(|x| x.ln()).sum::<f64>();
    for (v, b) in z.iter().zip(bounds) {
        if let Some(l) = b.lo {
            phi -= mu * (v - l).ln();
        }
        if let Some(h) = b.hi {
            phi -= mu * (h - v).ln();
        }
    }
    phi
}

/// How far along `dz` t_f (variable `t`) may move: by at most `trust` of itself
/// (`SqpSettings::tf_trust`, 0.2, the SQP's trust bound). A first Newton step from a poor
/// start can otherwise collapse it (seen on a 500-m turn-back: 85.6 s to 1.8 s in one step,
/// and no acceptable step after; with 0.5 that leg converged in 3.0 s, with 0.2 in 0.21 s).
pub(super) fn tf_cap(z: &[f64], dz: &[f64], t: usize, trust: f64) -> f64 {
    if dz[t] != 0.0 {
        (trust * z[t] / dz[t].abs()).min(1.0)
    } else {
        1.0
    }
}

/// The filter's test of a trial point against the current one (θ its violation, φ its
/// barrier function, dφ the barrier's slope along the step).
pub(super) struct Acceptance {
    pub th: f64,
    pub phi: f64,
    pub dphi: f64,
    pub theta_min: f64,
    pub theta_max: f64,
}

impl Acceptance {
    /// None: rejected; Some(true): accepted, and the current point goes into the filter;
    /// Some(false): accepted by the switching condition and Armijo, no filter entry.
    fn accepts(&self, filter: &[(f64, f64)], alpha: f64, tht: f64, phit: f64) -> Option<bool> {
        let (th, phi, dphi) = (self.th, self.phi, self.dphi);
        if !(tht.is_finite() && phit.is_finite()) || tht > self.theta_max {
            return None;
        }
        if filter.iter().any(|&(tf, pf)| tht >= tf && phit >= pf) {
            return None;
        }
        let switching =
            th <= self.theta_min && dphi < 0.0 && alpha * (-dphi).powf(2.3) > th.powf(1.1);
        let armijo = phit <= phi + 1e-4 * alpha * dphi;
        let ok = if switching {
            armijo
        } else {
            tht <= (1.0 - 1e-5) * th || phit <= phi - 1e-5 * th
        };
        ok.then_some(!switching || !armijo)
    }

    /// Whether the trial point is accepted; the current point goes into the filter when the
    /// rule says so.
    fn admit(&self, filter: &mut Vec<(f64, f64)>, alpha: f64, tht: f64, phit: f64) -> bool {
        let Some(entry) = self.accepts(filter, alpha, tht, phit) else {
            return false;
        };
        if entry {
            filter.push(((1.0 - 1e-5) * self.th, self.phi - 1e-5 * self.th));
        }
        true
    }
}

/// One iteration's search: the current point and its rows.
pub(super) struct Search<'a> {
    pub at: &'a Point,
    pub bounds: &'a [VarBound],
    pub pairs: &'a Pairs<'a>,
    /// Equality values c(z) and inequality values r(z) at the current point.
    pub c: &'a [f64],
    pub r_in: &'a [f64],
    pub mu: f64,
    /// t_f's variable and its trust share (`tf_cap`).
    pub t: usize,
    pub tf_trust: f64,
    /// The fraction-to-the-boundary τ.
    pub tau: f64,
}

/// The point a search accepted, the primal step length that reached it, and the direction
/// with its dual step length when that was a second-order correction rather than the step
/// given.
pub(super) struct Accepted {
    pub z: Vec<f64>,
    pub s: Vec<f64>,
    pub alpha: f64,
    pub corrected: Option<(Direction, f64)>,
}

impl Search<'_> {
    /// Backtracks from `alpha_max` along `d` until the filter accepts a point; after the
    /// first trial, if it made the constraints worse, tries second-order corrections, each
    /// one more solve on this iteration's factor (`correct(b_eq, r_in)`: the direction for
    /// those right-hand sides of the constraint rows). None when no α above 10⁻¹² is
    /// acceptable.
    pub fn run<P: OcpProblem>(
        &self,
        tr: &Transcription<'_, P>,
        d: &Direction,
        alpha_max: f64,
        test: &Acceptance,
        filter: &mut Vec<(f64, f64)>,
        stats: &mut SolveStats,
        mut correct: impl FnMut(&[f64], &[f64]) -> Option<Direction>,
    ) -> Option<Accepted> {
        let (z, sl, mu) = (self.pairs.z, self.pairs.sl, self.mu);
        let rows = &self.at.rows;
        let m = rows.b.len();
        let dz = d.dz();
        let a_dz = rows.a.mul(dz, m);
        let mut alpha = alpha_max;
        while alpha > 1e-12 {
            let zt: Vec<f64> = z.iter().zip(dz).map(|(a, b)| a + alpha * b).collect();
            let st: Vec<f64> = sl.iter().zip(&d.ds).map(|(a, b)| a + alpha * b).collect();
            let (ct, rt) = tr.ipm_trial_rows(&zt, self.at, &a_dz, alpha);
            let tht = theta(&ct, &rt, &st);
            let phit = barrier(self.bounds, tr.objective(&zt), &zt, &st, mu);
            tracing::trace!(
                "ipm line search: α {alpha:.2e} θ {tht:.3e} (now {:.3e}) φ {phit:.6e} (now {:.6e}, slope {:.2e})",
                test.th,
                test.phi,
                test.dphi
            );
            if test.admit(filter, alpha, tht, phit) {
                return Some(Accepted {
                    z: zt,
                    s: st,
                    alpha,
                    corrected: None,
                });
            }
            // The full step made the constraints worse (the Maratos effect near a solution,
            // where backtracking would shrink the step to nothing).
            if alpha == alpha_max && tht >= test.th {
                let first = Trial {
                    c: ct,
                    r: rt,
                    s: st,
                    theta: tht,
                };
                if let Some(a) = self.correct(tr, alpha, first, test, filter, stats, &mut correct) {
                    return Some(a);
                }
            }
            alpha *= 0.5;
        }
        stats.line_search_failures += 1;
        None
    }

    /// IPOPT's second-order corrections from the first trial point (step length `alpha`):
    /// the constraint rows' right-hand side becomes α·(the current values) + (the values at
    /// the trial point), accumulated over up to `SOC_MAX` corrections while each reduces the
    /// violation by `SOC_KAPPA`. A corrected point is judged as the full step would be.
    #[allow(clippy::too_many_arguments)]
    fn correct<P: OcpProblem>(
        &self,
        tr: &Transcription<'_, P>,
        alpha: f64,
        mut last: Trial,
        test: &Acceptance,
        filter: &mut Vec<(f64, f64)>,
        stats: &mut SolveStats,
        solve: &mut impl FnMut(&[f64], &[f64]) -> Option<Direction>,
    ) -> Option<Accepted> {
        let (z, sl) = (self.pairs.z, self.pairs.sl);
        let rows = &self.at.rows;
        let mut c_soc: Vec<f64> = self
            .c
            .iter()
            .zip(&last.c)
            .map(|(a, b)| alpha * a + b)
            .collect();
        let mut r_soc: Vec<f64> = (0..sl.len())
            .map(|i| alpha * (self.r_in[i] - sl[i]) + (last.r[i] - last.s[i]))
            .collect();
        for _ in 0..SOC_MAX {
            stats.second_order_corrections += 1;
            let b_eq: Vec<f64> = c_soc.iter().map(|x| -x).collect();
            // The right-hand side takes inequality values, whose residual is r − s.
            let r_arg: Vec<f64> = r_soc.iter().zip(sl).map(|(r, s)| r + s).collect();
            let dc = solve(&b_eq, &r_arg)?;
            let (reach, reach_dual) = self.pairs.reach(&dc, self.tau);
            let dzc = dc.dz();
            let ac = reach.min(tf_cap(z, dzc, self.t, self.tf_trust));
            let a_dzc = rows.a.mul(dzc, rows.b.len());
            let zc: Vec<f64> = z.iter().zip(dzc).map(|(a, b)| a + ac * b).collect();
            let sc: Vec<f64> = sl.iter().zip(&dc.ds).map(|(a, b)| a + ac * b).collect();
            let (cc, rc) = tr.ipm_trial_rows(&zc, self.at, &a_dzc, ac);
            let thc = theta(&cc, &rc, &sc);
            let phic = barrier(self.bounds, tr.objective(&zc), &zc, &sc, self.mu);
            if test.admit(filter, alpha, thc, phic) {
                return Some(Accepted {
                    z: zc,
                    s: sc,
                    alpha: ac,
                    corrected: Some((dc, reach_dual)),
                });
            }
            if !(thc <= SOC_KAPPA * last.theta) {
                return None;
            }
            for (a, b) in c_soc.iter_mut().zip(&cc) {
                *a = ac * *a + b;
            }
            for i in 0..r_soc.len() {
                r_soc[i] = ac * r_soc[i] + (rc[i] - sc[i]);
            }
            last = Trial {
                c: cc,
                r: rc,
                s: sc,
                theta: thc,
            };
        }
        None
    }
}

/// A trial point's constraint values, slacks and violation.
struct Trial {
    c: Vec<f64>,
    r: Vec<f64>,
    s: Vec<f64>,
    theta: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_at(th: f64, dphi: f64) -> Acceptance {
        Acceptance {
            th,
            phi: 10.0,
            dphi,
            theta_min: 1e-4,
            theta_max: 1e4,
        }
    }

    #[test]
    fn a_lower_violation_is_accepted_and_enters_the_filter() {
        let t = test_at(1.0, 1.0);
        let mut filter = Vec::new();
        assert!(t.admit(&mut filter, 1.0, 0.5, 11.0));
        assert_eq!(filter, vec![((1.0 - 1e-5) * 1.0, 10.0 - 1e-5)]);
        // A point better than the current one but dominated by an entry of the filter (no
        // better in θ nor in φ) is refused.
        let mut filter = vec![(0.5, 9.0)];
        assert!(!t.admit(&mut filter, 1.0, 0.6, 9.5));
        assert!(t.admit(&mut filter, 1.0, 0.6, 8.9));
        assert_eq!(filter.len(), 2);
    }

    #[test]
    fn neither_lower_violation_nor_lower_barrier_is_refused() {
        let t = test_at(1.0, 1.0);
        let mut filter = Vec::new();
        assert!(!t.admit(&mut filter, 1.0, 1.0, 10.0));
        assert!(!t.admit(&mut filter, 1.0, f64::NAN, 9.0));
        assert!(!t.admit(&mut filter, 1.0, 2e4, 0.0));
        assert!(filter.is_empty());
    }

    #[test]
    fn near_feasibility_a_descent_step_needs_armijo_and_adds_no_entry() {
        // θ below θ_min and a descent direction: the switching condition holds, so the
        // barrier must fall by Armijo's share of the slope.
        let t = test_at(1e-6, -1.0);
        let mut filter = Vec::new();
        assert!(t.admit(&mut filter, 0.5, 2e-6, 10.0 - 0.5 * 1e-4 - 1e-9));
        assert!(filter.is_empty());
        // A decrease short of Armijo's is refused even though θ stayed small.
        assert!(!t.admit(&mut filter, 0.5, 1e-7, 10.0 - 1e-6));
    }
}
