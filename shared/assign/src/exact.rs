//! Exact MBMTSP for small instances, the test oracle: Held–Karp per UAV gives the best route
//! cost of every target subset, then a DP over UAVs and subset partitions keeps, per set of
//! covered targets, the Pareto set of (Σ C_i, max C_i), which handles the max term exactly.
//!
//! Scaling (measured on the 2-core dev machine, release, λ = 0.5, see docs/benchmarks.md):
//! the work is about `m·3^n·P` (P = Pareto set size, 1 when λ ∈ {0, 1}) plus `m·2^n·n²`
//! for Held–Karp. n = 12 takes 0.03–0.09 s (3–4 UAVs), n = 14 0.7–1.5 s (4–5 UAVs),
//! n = 16 10–34 s (5–7 UAVs). Beyond [`ExactOptions::max_targets`] (default 16) or the time
//! limit it refuses with an [`ExactError`] instead of running on.

use crate::problem::{Assignment, Problem};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Limits of the exact solver.
#[derive(Debug, Clone)]
pub struct ExactOptions {
    /// Refuse instances with more targets (memory is `m·2^n·P` points).
    pub max_targets: usize,
    /// Give up (with [`ExactError::TimeLimit`]) after this long.
    pub time_limit_s: f64,
}

impl Default for ExactOptions {
    fn default() -> Self {
        Self {
            max_targets: 16,
            time_limit_s: 60.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExactError {
    #[error("{n} targets is beyond the exact solver's limit of {limit}")]
    TooLarge { n: usize, limit: usize },
    #[error("the exact solver hit its time limit of {0} s")]
    TimeLimit(f64),
    #[error("no feasible assignment exists (proven by the exact solver)")]
    Infeasible,
}

/// An optimal assignment.
#[derive(Debug, Clone)]
pub struct ExactSolution {
    pub assignment: Assignment,
    pub objective: f64,
}

struct Deadline {
    end: Instant,
    limit_s: f64,
    tick: u32,
}

impl Deadline {
    fn new(limit_s: f64) -> Self {
        let secs = if limit_s.is_finite() && limit_s > 0.0 {
            limit_s.min(1e9)
        } else {
            0.0
        };
        Self {
            end: Instant::now() + Duration::from_secs_f64(secs),
            limit_s,
            tick: 0,
        }
    }
    /// Cheap to call in inner loops: the clock is read every 4096 calls.
    #[inline]
    fn check(&mut self) -> Result<(), ExactError> {
        self.tick = self.tick.wrapping_add(1);
        if self.tick & 4095 == 0 && Instant::now() > self.end {
            return Err(ExactError::TimeLimit(self.limit_s));
        }
        Ok(())
    }
}

/// Held–Karp for UAV `u`: best route cost for every subset of targets (index = bit mask).
fn subset_costs(p: &Problem, u: usize, dl: &mut Deadline) -> Result<Vec<f64>, ExactError> {
    let n = p.n_targets();
    let base = n;
    let full = 1usize << n;
    // dp[mask * n + last]: cheapest entry → (mask, in some order) ending at `last`.
    let mut dp = vec![f64::INFINITY; full * n];
    for j in 0..n {
        dp[(1 << j) * n + j] = p.cost(u, base, j);
    }
    let mut best = vec![f64::INFINITY; full];
    best[0] = p.cost(u, base, base);
    for mask in 1..full {
        dl.check()?;
        let mut b = f64::INFINITY;
        for last in 0..n {
            let v = dp[mask * n + last];
            if !v.is_finite() {
                continue;
            }
            b = b.min(v + p.cost(u, last, base));
            let mut rest = !mask & (full - 1);
            while rest != 0 {
                let k = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                let c = v + p.cost(u, last, k);
                let slot = &mut dp[(mask | 1 << k) * n + k];
                if c < *slot {
                    *slot = c;
                }
            }
        }
        best[mask] = b;
    }
    Ok(best)
}

/// Best order for UAV `u` over exactly `targets` (small Held–Karp with parents).
fn best_route(p: &Problem, u: usize, targets: &[usize]) -> Vec<usize> {
    let k = targets.len();
    if k == 0 {
        return Vec::new();
    }
    let base = p.n_targets();
    let full = 1usize << k;
    let mut dp = vec![f64::INFINITY; full * k];
    let mut parent = vec![usize::MAX; full * k];
    for j in 0..k {
        dp[(1 << j) * k + j] = p.cost(u, base, targets[j]);
    }
    for mask in 1..full {
        for last in 0..k {
            let v = dp[mask * k + last];
            if !v.is_finite() {
                continue;
            }
            for nxt in 0..k {
                if mask & (1 << nxt) != 0 {
                    continue;
                }
                let c = v + p.cost(u, targets[last], targets[nxt]);
                let idx = (mask | 1 << nxt) * k + nxt;
                if c < dp[idx] {
                    dp[idx] = c;
                    parent[idx] = last;
                }
            }
        }
    }
    let fm = full - 1;
    let mut last = (0..k)
        .min_by(|&a, &b| {
            let ca = dp[fm * k + a] + p.cost(u, targets[a], base);
            let cb = dp[fm * k + b] + p.cost(u, targets[b], base);
            ca.total_cmp(&cb)
        })
        .unwrap_or(0);
    let mut mask = fm;
    let mut order = Vec::with_capacity(k);
    loop {
        order.push(targets[last]);
        let par = parent[mask * k + last];
        mask &= !(1 << last);
        if mask == 0 || par == usize::MAX {
            break;
        }
        last = par;
    }
    order.reverse();
    order
}

/// One Pareto point: (sum, max) of the UAVs so far, and how it was built (the set of the
/// last UAV and the index of the point it extends at the previous level).
#[derive(Clone, Copy, Debug)]
struct Point {
    sum: f64,
    max: f64,
    set: u32,
    prev: u32,
}

/// Keeps the non-dominated points; with λ ∈ {0, 1} the objective is monotone in a single
/// coordinate, so one point (the best in it) is enough and the DP becomes scalar.
fn pareto(cands: &mut Vec<Point>, lambda: f64) {
    if cands.len() <= 1 {
        return;
    }
    if lambda == 1.0 || lambda == 0.0 {
        let key = |q: &Point| {
            if lambda == 1.0 {
                (q.sum, q.max)
            } else {
                (q.max, q.sum)
            }
        };
        let best = *cands
            .iter()
            .min_by(|a, b| {
                key(a)
                    .partial_cmp(&key(b))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .expect("non-empty");
        cands.clear();
        cands.push(best);
        return;
    }
    cands.sort_by(|a, b| a.sum.total_cmp(&b.sum).then(a.max.total_cmp(&b.max)));
    let mut kept = 0;
    let mut best_max = f64::INFINITY;
    for i in 0..cands.len() {
        if cands[i].max < best_max {
            best_max = cands[i].max;
            cands[kept] = cands[i];
            kept += 1;
        }
    }
    cands.truncate(kept);
}

/// Solves `p` to optimality or refuses (too many targets, time limit, infeasible).
pub fn solve_exact(p: &Problem, opts: &ExactOptions) -> Result<ExactSolution, ExactError> {
    let n = p.n_targets();
    let limit = opts.max_targets.min(24);
    if n > limit {
        return Err(ExactError::TooLarge { n, limit });
    }
    let mut dl = Deadline::new(opts.time_limit_s);
    let m = p.n_uavs();
    let full = 1usize << n;
    let g: Vec<Vec<f64>> = (0..m)
        .map(|u| subset_costs(p, u, &mut dl))
        .collect::<Result<_, _>>()?;

    // levels[i][mask]: Pareto points of UAVs 0..=i covering exactly `mask`.
    let mut levels: Vec<Vec<Vec<Point>>> = Vec::with_capacity(m);
    levels.push(
        (0..full)
            .map(|mask| {
                let c = g[0][mask];
                if c.is_finite() {
                    vec![Point {
                        sum: c,
                        max: c,
                        set: mask as u32,
                        prev: 0,
                    }]
                } else {
                    Vec::new()
                }
            })
            .collect(),
    );
    let mut cands = Vec::new();
    for (u, gu) in g.iter().enumerate().skip(1) {
        let prev = &levels[u - 1];
        let last = u == m - 1;
        // The last UAV only needs the full set.
        let masks: Box<dyn Iterator<Item = usize>> = if last {
            Box::new(std::iter::once(full - 1))
        } else {
            Box::new(0..full)
        };
        let mut level = vec![Vec::new(); full];
        for mask in masks {
            cands.clear();
            // Enumerate the submask `s` given to UAV u (including the empty set).
            let mut s = mask;
            loop {
                dl.check()?;
                let c = gu[s];
                if c.is_finite() {
                    for (idx, q) in prev[mask & !s].iter().enumerate() {
                        cands.push(Point {
                            sum: q.sum + c,
                            max: q.max.max(c),
                            set: s as u32,
                            prev: idx as u32,
                        });
                    }
                }
                if s == 0 {
                    break;
                }
                s = (s - 1) & mask;
            }
            pareto(&mut cands, p.lambda());
            level[mask] = cands.clone();
        }
        levels.push(level);
    }

    let top = &levels[m - 1][full - 1];
    let (best_idx, best) = top
        .iter()
        .enumerate()
        .map(|(i, q)| (i, p.combine(q.sum, q.max)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or(ExactError::Infeasible)?;

    let mut sets = vec![0u32; m];
    let mut mask = full - 1;
    let mut idx = best_idx;
    for u in (0..m).rev() {
        let q = levels[u][mask][idx];
        sets[u] = q.set;
        mask &= !(q.set as usize);
        idx = q.prev as usize;
    }
    let routes = sets
        .iter()
        .enumerate()
        .map(|(u, &s)| {
            let members: Vec<usize> = (0..n).filter(|&j| s & (1 << j) != 0).collect();
            best_route(p, u, &members)
        })
        .collect();
    Ok(ExactSolution {
        assignment: Assignment { routes },
        objective: best,
    })
}
