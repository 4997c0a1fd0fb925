//! Time-bounded heuristic for large MBMTSP instances: greedy insertion, then simulated
//! annealing over ruin-and-recreate steps (string removals around a seed target, as in
//! SISR) each followed by a local search of relocate / or-opt, swap / cross-exchange, 2-opt*
//! and intra-route 2-opt moves. Every move is judged on F itself (plus a tiny Σ tie-break),
//! so the max term steers it: the longest route is the one whose shortening pays.//!
//! Pieces: `instance` (costs and F'), `routes` (a solution with O(1) segment costs and F'
//! after a move), `moves` (the local search), `ruin_recreate` (SISR steps and the first
//! solution); this file holds the options and the annealing loop.

mod instance;
mod moves;
mod routes;
mod ruin_recreate;

use crate::problem::{Assignment, Problem};
use instance::Instance;
use moves::Search;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use routes::Solution;
use std::time::{Duration, Instant};

/// Effort of the search. The search stops at the first of: `iterations`, the work budget
/// (`work_per_second × time_limit_s` evaluated moves, when `work_per_second` is `Some`),
/// and the wall clock (`time_limit_s`). Only the wall clock depends on the machine: a run
/// that stops on iterations or work gives the same answer for the same seed anywhere
/// ([`HeuristicResult::reproducible`] says which).
#[derive(Debug, Clone)]
pub struct HeuristicOptions {
    pub seed: u64,
    pub time_limit_s: f64,
    pub iterations: Option<u64>,
    /// Deterministic work units per second of `time_limit_s`; `None` = time only.
    pub work_per_second: Option<f64>,
    /// Neighbours per target for the granular local search.
    pub neighbours: usize,
    /// Mean number of targets removed by one ruin step (SISR's c̄).
    pub mean_removed: f64,
    /// Share of ruin steps that remove 3.5 × `mean_removed` on average.
    pub big_ruin_share: f64,
    /// Longest string removed from one route (SISR's L_max).
    pub max_string: usize,
    /// Start and end temperature, in units of the mean edge of the initial solution.
    pub t_start: f64,
    pub t_end: f64,
    /// Independent annealing runs at the start (see `multi_start_share`).
    pub starts: usize,
    /// Share of the effort spent on the `starts` runs; the rest refines the best.
    pub multi_start_share: f64,
    /// Start temperature of the refining phase, relative to `t_start`.
    pub final_reheat: f64,
    /// Weight of Σ C_i added to F during the search (times 1 − λ): with a max term many
    /// moves leave F unchanged, and a shorter total makes room for the longest route.
    pub tie_break: f64,
}

/// Calibrated on the 2-core dev machine, which does 55–65 M work units per second on one
/// core when idle: the budget, not the clock, then ends a run at about half its time
/// limit, so runs stay reproducible on a machine up to about twice as loaded or slow.
pub const DEFAULT_WORK_PER_SECOND: f64 = 30.0e6;

impl Default for HeuristicOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            time_limit_s: 1.0,
            iterations: None,
            work_per_second: Some(DEFAULT_WORK_PER_SECOND),
            neighbours: 12,
            mean_removed: 10.0,
            big_ruin_share: 0.3,
            max_string: 10,
            t_start: 0.5,
            t_end: 0.005,
            tie_break: 1e-2,
            starts: 4,
            multi_start_share: 0.6,
            final_reheat: 0.3,
        }
    }
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    Iterations,
    WorkBudget,
    TimeLimit,
    /// Nothing to search (no targets).
    Trivial,
}

#[derive(Debug, Clone)]
pub struct HeuristicResult {
    /// Best assignment found; it may use forbidden edges when none better was found,
    /// check with [`Problem::evaluate`].
    pub assignment: Assignment,
    pub iterations: u64,
    pub work: u64,
    pub stop: StopReason,
    /// True when the stop did not depend on the wall clock.
    pub reproducible: bool,
}

/// Runs the heuristic. Never fails: with forbidden edges it may return an assignment that
/// uses one (when it found no feasible one); [`Problem::evaluate`] tells.
pub fn solve_heuristic(p: &Problem, opts: &HeuristicOptions) -> HeuristicResult {
    let start = Instant::now();
    let inst = Instance::new(p, opts.tie_break.max(0.0));
    let n = inst.n;
    let m = inst.m;
    if n == 0 {
        return HeuristicResult {
            assignment: Assignment {
                routes: vec![Vec::new(); m],
            },
            iterations: 0,
            work: 0,
            stop: StopReason::Trivial,
            reproducible: true,
        };
    }
    let time_limit = if opts.time_limit_s.is_finite() && opts.time_limit_s > 0.0 {
        opts.time_limit_s.min(1e9)
    } else {
        0.0
    };
    let deadline = start + Duration::from_secs_f64(time_limit);
    let work_budget = opts
        .work_per_second
        .map(|r| (r.max(0.0) * time_limit).min(u64::MAX as f64 / 2.0) as u64);
    let mut search = Search {
        inst: &inst,
        rng: ChaCha8Rng::seed_from_u64(opts.seed),
        work: 0,
        k_neigh: opts.neighbours.max(1),
    };

    let mut cur = search.construct(false);
    let mut cur_phase = 0;
    let mut active = vec![false; m];

    let real = |s: &Solution| (p.combine(s.sum, s.max()), s.sum);
    let mut best = cur.clone();
    let mut best_key = real(&best);
    // The temperature scale: the mean edge of the first solution, or of the instance when
    // that solution pays for forbidden edges (the penalty would make it meaningless).
    let per_edge = {
        let f = p.combine(cur.sum, cur.max());
        let edges =
            inst.lambda * (n + m) as f64 + (1.0 - inst.lambda) * (n as f64 / m as f64 + 1.0);
        let from_solution = f / edges.max(1.0);
        if cur.max() < inst.big {
            from_solution.max(1e-12)
        } else {
            inst.mean_cost.max(1e-12)
        }
    };
    let t0 = opts.t_start * per_edge;
    let t1 = (opts.t_end * per_edge).min(t0);

    let mut it: u64 = 0;
    let stop = loop {
        if let Some(cap) = opts.iterations
            && it >= cap
        {
            break StopReason::Iterations;
        }
        if let Some(b) = work_budget
            && search.work >= b
        {
            break StopReason::WorkBudget;
        }
        if Instant::now() >= deadline {
            break StopReason::TimeLimit;
        }
        // Progress through the run on the deterministic clocks when there is one, so that
        // the cooling schedule itself is reproducible.
        let mut frac: f64 = 0.0;
        let mut have_det = false;
        if let Some(cap) = opts.iterations {
            frac = frac.max(it as f64 / cap.max(1) as f64);
            have_det = true;
        }
        if let Some(b) = work_budget {
            frac = frac.max(search.work as f64 / b.max(1) as f64);
            have_det = true;
        }
        if !have_det {
            frac = start.elapsed().as_secs_f64() / time_limit.max(1e-9);
        }
        // Phases: `starts` independent annealing runs from different constructions share
        // the first `multi_start_share` of the effort (the border between routes, which
        // decides the max, is mostly settled early and differs between runs), then the best
        // of all is annealed again from a lower temperature.
        let frac = frac.min(1.0);
        let starts = opts.starts.max(1);
        let share = if starts > 1 {
            opts.multi_start_share.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (phase, local) = if frac < share {
            let x = frac / share * starts as f64;
            ((x as usize).min(starts - 1), x.fract())
        } else {
            (
                starts,
                if share < 1.0 {
                    (frac - share) / (1.0 - share)
                } else {
                    1.0
                },
            )
        };
        if phase != cur_phase {
            cur_phase = phase;
            if phase < starts {
                cur = search.construct(true);
            } else {
                cur = best.clone();
            }
        }
        let (a, b) = if phase < starts || share == 0.0 {
            (t0, t1)
        } else {
            ((t0 * opts.final_reheat).max(t1), t1)
        };
        let temp = a * (b / a).powf(local);

        let mut cand = cur.clone();
        search.work += n as u64;
        active.fill(false);
        let mut removed = search.ruin(&mut cand, opts, &mut active);
        search.sort_removed(&mut removed);
        search.recreate(&mut cand, &removed, &mut active, true);
        search.local_search(&mut cand, &mut active);

        let fc = cand.objective(&inst);
        let fo = cur.objective(&inst);
        let u: f64 = search.rng.random::<f64>().max(1e-300);
        if fc < fo - temp * u.ln() {
            cur = cand;
            let key = real(&cur);
            let tol = 1e-12 * (1.0 + key.0.abs());
            if key.0 < best_key.0 - tol || (key.0 <= best_key.0 + tol && key.1 < best_key.1 - tol) {
                best = cur.clone();
                best_key = key;
            }
        }
        it += 1;
    };
    HeuristicResult {
        assignment: best.assignment(),
        iterations: it,
        work: search.work,
        stop,
        reproducible: stop != StopReason::TimeLimit,
    }
}
