//! A GPM solution in physical units, its Lagrange interpolation within each interval (the
//! transcription's own polynomials, docs/specification.md "Stage 3") and resampling on a ≤ 1 s grid for output.

use crate::lg::LgInterval;

#[derive(Debug, Clone)]
pub struct IntervalSolution {
    pub t0: f64,
    pub t1: f64,
    pub lg: LgInterval,
    /// States at τ0 = −1 and the N LG points.
    pub x: Vec<Vec<f64>>,
    /// Controls at the N LG points.
    pub u: Vec<Vec<f64>>,
    /// State at τ = 1 (the Gauss-quadrature end state, = next interval's τ0 state).
    pub x_end: Vec<f64>,
}

impl IntervalSolution {
    fn tau(&self, t: f64) -> f64 {
        (2.0 * (t - self.t0) / (self.t1 - self.t0) - 1.0).clamp(-1.0, 1.0)
    }
    pub fn state_at(&self, t: f64) -> Vec<f64> {
        let tau = self.tau(t);
        if tau == 1.0 {
            return self.x_end.clone();
        }
        let b = self.lg.state_basis(tau);
        combine(&b, &self.x)
    }
    pub fn control_at(&self, t: f64) -> Vec<f64> {
        let b = self.lg.control_basis(self.tau(t));
        combine(&b, &self.u)
    }
}

fn combine(b: &[f64], v: &[Vec<f64>]) -> Vec<f64> {
    let mut out = vec![0.0; v[0].len()];
    for (bi, vi) in b.iter().zip(v) {
        for (o, x) in out.iter_mut().zip(vi) {
            *o += bi * x;
        }
    }
    out
}

/// The result of a solve: always present, with an honest status.
#[derive(Debug, Clone)]
pub struct GpmSolution {
    pub t_f: f64,
    pub intervals: Vec<IntervalSolution>,
    pub x_final: Vec<f64>,
    pub status: SolveStatus,
    pub stats: SolveStats,
}

/// States and controls on a time grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
}

impl GpmSolution {
    /// Index of the interval holding time t (the earlier one at a shared boundary).
    pub fn interval_index(&self, t: f64) -> usize {
        self.intervals
            .iter()
            .position(|iv| t <= iv.t1)
            .unwrap_or(self.intervals.len() - 1)
    }
    pub fn state_at(&self, t: f64) -> Vec<f64> {
        if t >= self.t_f {
            return self.x_final.clone();
        }
        self.intervals[self.interval_index(t)].state_at(t)
    }
    pub fn control_at(&self, t: f64) -> Vec<f64> {
        self.intervals[self.interval_index(t)].control_at(t)
    }
    /// Samples at most `dt_max` apart, both ends included, uniformly spaced.
    pub fn resample(&self, dt_max: f64) -> Trajectory {
        let k = (self.t_f / dt_max).ceil().max(1.0) as usize;
        // The last sample at t_f exactly: t_f·k/k can round away from it.
        let t: Vec<f64> = (0..=k)
            .map(|i| {
                if i == k {
                    self.t_f
                } else {
                    self.t_f * i as f64 / k as f64
                }
            })
            .collect();
        Trajectory {
            x: t.iter().map(|&ti| self.state_at(ti)).collect(),
            u: t.iter().map(|&ti| self.control_at(ti)).collect(),
            t,
        }
    }
    /// Time of every collocation node with its state and control.
    pub fn nodes(&self) -> Trajectory {
        let mut out = Trajectory {
            t: vec![],
            x: vec![],
            u: vec![],
        };
        for iv in &self.intervals {
            for (k, u) in iv.u.iter().enumerate() {
                let tau = iv.lg.support[k + 1];
                out.t.push(iv.t0 + (tau + 1.0) / 2.0 * (iv.t1 - iv.t0));
                out.x.push(iv.x[k + 1].clone());
                out.u.push(u.clone());
            }
        }
        out
    }
}

/// How a solve ended. Never an error: an unconverged leg is an answer too.
#[derive(Debug, Clone, PartialEq)]
pub enum SolveStatus {
    Converged,
    IterationLimit,
    /// Shown locally: the elastic QP, which minimises the linearised violation, cannot
    /// reduce it at an iterate that still violates the constraints.
    Infeasible {
        reason: String,
    },
    /// The solver gave up (a QP failed in every mode); this proves nothing about the leg.
    SolverFailed {
        reason: String,
    },
}

impl SolveStatus {
    pub fn is_converged(&self) -> bool {
        matches!(self, SolveStatus::Converged)
    }
}

/// Counters and timings of one solve.
#[derive(Debug, Clone, Default)]
pub struct SolveStats {
    /// QPs of the SQP, or iterations of the interior-point method (an iteration solved again
    /// after its line search failed counts again, `line_search_retries`).
    pub qps: usize,
    pub elastic_qps: usize,
    /// QPs re-solved with 100× Hessian regularisation after a numerical failure.
    pub regularised_retries: usize,
    pub line_search_failures: usize,
    /// Second-order corrections the interior point's line search tried.
    pub second_order_corrections: usize,
    /// Interior-point iterations solved again with a larger shift after their line search
    /// failed.
    pub line_search_retries: usize,
    /// Meshes the interior point did not solve from the start it was given, so that the
    /// fallbacks of `LegOptions::solve_mesh` ran (a fixed duration first when its line search
    /// had stalled, then the SQP unless the leg's coarse mesh had failed).
    pub fallbacks: usize,
    /// Clarabel's interior-point iterations (SQP), or the interior-point method's KKT
    /// factorisations.
    pub ipm_iterations: usize,
    pub qp_rebuilds: usize,
    /// QPs solved by the warm-started dual active-set method (accepted because they
    /// satisfied the full QP's optimality conditions; with `least_squares_multiplier_start`
    /// also its first, multiplier-only QP), and attempts that were not accepted.
    pub active_set_qps: usize,
    pub active_set_rejections: usize,
    /// QPs of the coarse-mesh start (`LegOptions::coarse_start_interval_s`), included in
    /// the counts above.
    pub coarse_qps: usize,
    /// QPs of the refinement re-solve (`LegOptions::refine_above_m`), included above.
    pub refine_qps: usize,
    pub time_s: f64,
    pub qp_time_s: f64,
    pub n_variables: usize,
    pub n_rows: usize,
    pub final_violation: f64,
}

impl SolveStats {
    /// Adds a coarse-mesh solve's counts (its QPs also as `coarse_qps`).
    pub fn absorb_coarse(&mut self, c: &SolveStats) {
        self.absorb(c);
        self.coarse_qps += c.qps;
    }

    /// Adds the work of another solve of the same leg (a coarse start, a refinement).
    pub fn absorb(&mut self, o: &SolveStats) {
        self.qps += o.qps;
        self.elastic_qps += o.elastic_qps;
        self.regularised_retries += o.regularised_retries;
        self.line_search_failures += o.line_search_failures;
        self.second_order_corrections += o.second_order_corrections;
        self.line_search_retries += o.line_search_retries;
        self.fallbacks += o.fallbacks;
        self.ipm_iterations += o.ipm_iterations;
        self.qp_rebuilds += o.qp_rebuilds;
        self.active_set_qps += o.active_set_qps;
        self.active_set_rejections += o.active_set_rejections;
        self.coarse_qps += o.coarse_qps;
        self.refine_qps += o.refine_qps;
        self.time_s += o.time_s;
        self.qp_time_s += o.qp_time_s;
    }
}
