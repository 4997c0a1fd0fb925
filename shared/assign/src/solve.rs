//! The top-level entry point: exact when the instance is small enough (the answer is then
//! proven optimal), the heuristic otherwise, and the result re-evaluated from its routes.

use crate::exact::{ExactError, ExactOptions, solve_exact};
use crate::heuristic::{HeuristicOptions, StopReason, solve_heuristic};
use crate::problem::{Assignment, Evaluation, Problem};
use std::time::Instant;
use thiserror::Error;

#[derive(Debug, Clone)]
pub struct SolveOptions {
    /// Seed, time limit and effort of the heuristic; the time limit bounds the whole call.
    pub heuristic: HeuristicOptions,
    /// Instances with at most this many targets go to the exact solver first (12 targets
    /// take well under a second even with 7 UAVs and λ = 0.5; see [`crate::exact`]). If the
    /// exact solver runs out of the time limit the heuristic gets what is left, and the
    /// answer then depends on the machine's speed: keep this small for reproducible runs.
    pub exact_max_targets: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            heuristic: HeuristicOptions::default(),
            exact_max_targets: 12,
        }
    }
}

impl SolveOptions {
    pub fn new(time_limit_s: f64, seed: u64) -> Self {
        let mut o = Self::default();
        o.heuristic.time_limit_s = time_limit_s;
        o.heuristic.seed = seed;
        o
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// No targets: every UAV flies entry → exit.
    Trivial,
    Exact,
    Heuristic,
}

#[derive(Debug, Clone)]
pub struct Solution {
    pub assignment: Assignment,
    /// Recomputed from the routes by [`Problem::evaluate`].
    pub evaluation: Evaluation,
    pub proven_optimal: bool,
    pub method: Method,
    /// The heuristic's stop reason (None for exact and trivial).
    pub stop: Option<StopReason>,
    /// Same seed and options give the same answer on any machine.
    pub reproducible: bool,
    pub iterations: u64,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    #[error("no feasible assignment exists (proven by the exact solver)")]
    InfeasibleProven,
    #[error(
        "no feasible assignment found: every route set the heuristic found uses a forbidden edge"
    )]
    InfeasibleNotFound,
}

/// Solves `p`: trivially, exactly (small instances) or heuristically.
pub fn solve(p: &Problem, opts: &SolveOptions) -> Result<Solution, SolveError> {
    let start = Instant::now();
    let m = p.n_uavs();
    let n = p.n_targets();
    let finish = |assignment: Assignment, method, stop, reproducible, iterations| {
        let evaluation = p
            .evaluate(&assignment)
            .map_err(|_| SolveError::InfeasibleNotFound)?;
        Ok(Solution {
            assignment,
            evaluation,
            proven_optimal: method != Method::Heuristic,
            method,
            stop,
            reproducible,
            iterations,
        })
    };
    if n == 0 {
        let a = Assignment {
            routes: vec![Vec::new(); m],
        };
        return match p.evaluate(&a) {
            Ok(_) => finish(a, Method::Trivial, None, true, 0),
            Err(_) => Err(SolveError::InfeasibleProven),
        };
    }
    if n <= opts.exact_max_targets {
        let eo = ExactOptions {
            max_targets: opts.exact_max_targets,
            time_limit_s: opts.heuristic.time_limit_s,
        };
        match solve_exact(p, &eo) {
            Ok(s) => return finish(s.assignment, Method::Exact, None, true, 0),
            Err(ExactError::Infeasible) => return Err(SolveError::InfeasibleProven),
            Err(ExactError::TooLarge { .. } | ExactError::TimeLimit(_)) => {}
        }
    }
    let mut ho = opts.heuristic.clone();
    ho.time_limit_s = (ho.time_limit_s - start.elapsed().as_secs_f64()).max(0.0);
    let r = solve_heuristic(p, &ho);
    finish(
        r.assignment,
        Method::Heuristic,
        Some(r.stop),
        r.reproducible,
        r.iterations,
    )
}
