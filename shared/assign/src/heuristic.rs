//! Time-bounded heuristic for large MBMTSP instances: greedy insertion, then simulated
//! annealing over ruin-and-recreate steps (string removals around a seed target, as in
//! SISR) each followed by a local search of relocate / or-opt, swap / cross-exchange, 2-opt*
//! and intra-route 2-opt moves. Every move is judged on F itself (plus a tiny Σ tie-break),
//! so the max term steers it: the longest route is the one whose shortening pays.

// Index loops walk several parallel arrays (nodes, prefix sums) at once; iterators would
// hide the offsets that the move formulas are written in.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use crate::problem::{Assignment, Problem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

const NONE: usize = usize::MAX;

/// The instance as the search sees it: forbidden edges become a large finite penalty, so
/// that the search can pass through infeasible states and still compare them.
struct Inst {
    n: usize,
    m: usize,
    w: usize,
    lambda: f64,
    eps: f64,
    d: Vec<Vec<f64>>,
    /// UAVs with equal target → target blocks share a class, letting segment costs be
    /// reused from prefix sums across routes.
    class: Vec<usize>,
    /// Per target, the other targets from nearest to farthest.
    order: Vec<Vec<u32>>,
    /// Per target, UAVs sorted by entry + exit cost to it (the "near base" routes).
    near_uavs: Vec<Vec<u32>>,
    /// Per target, how far it is from the bases (mean over UAVs of entry + exit).
    base_dist: Vec<f64>,
    /// Cost of a forbidden edge.
    big: f64,
    /// Mean allowed edge cost.
    mean_cost: f64,
}

impl Inst {
    fn new(p: &Problem, tie_break: f64) -> Self {
        let n = p.n_targets();
        let m = p.n_uavs();
        let w = n + 1;
        let mut cmax = 0.0f64;
        let (mut csum, mut ccount) = (0.0f64, 0usize);
        for u in 0..m {
            for &c in p.matrix(u) {
                if c.is_finite() {
                    cmax = cmax.max(c);
                    csum += c;
                    ccount += 1;
                }
            }
        }
        let big = (cmax + 1.0) * (n as f64 + 2.0) * 10.0;
        let d: Vec<Vec<f64>> = (0..m)
            .map(|u| {
                p.matrix(u)
                    .iter()
                    .map(|&c| if c.is_finite() { c } else { big })
                    .collect()
            })
            .collect();
        let mut class = vec![0; m];
        for u in 0..m {
            class[u] = u;
            for v in 0..u {
                let same = (0..n).all(|a| (0..n).all(|b| d[u][a * w + b] == d[v][a * w + b]));
                if same {
                    class[u] = class[v];
                    break;
                }
            }
        }
        let mut order = Vec::with_capacity(n);
        for a in 0..n {
            let mut others: Vec<u32> = (0..n as u32).filter(|&b| b as usize != a).collect();
            let key = |b: u32| {
                let b = b as usize;
                (0..m)
                    .map(|u| d[u][a * w + b].min(d[u][b * w + a]))
                    .fold(f64::INFINITY, f64::min)
            };
            others.sort_by(|&x, &y| key(x).total_cmp(&key(y)).then(x.cmp(&y)));
            order.push(others);
        }
        let mut near_uavs = Vec::with_capacity(n);
        let mut base_dist = Vec::with_capacity(n);
        for a in 0..n {
            let key = |u: usize| d[u][n * w + a] + d[u][a * w + n];
            let mut us: Vec<u32> = (0..m as u32).collect();
            us.sort_by(|&x, &y| key(x as usize).total_cmp(&key(y as usize)).then(x.cmp(&y)));
            near_uavs.push(us);
            base_dist.push((0..m).map(key).sum::<f64>() / m as f64);
        }
        let lambda = p.lambda();
        Self {
            n,
            m,
            w,
            lambda,
            // Under a flat max, a shorter total still makes room: break ties on Σ.
            eps: tie_break * (1.0 - lambda),
            d,
            class,
            order,
            near_uavs,
            base_dist,
            big,
            mean_cost: csum / ccount.max(1) as f64,
        }
    }

    #[inline]
    fn c(&self, u: usize, a: usize, b: usize) -> f64 {
        self.d[u][a * self.w + b]
    }

    #[inline]
    fn f(&self, sum: f64, max: f64) -> f64 {
        self.lambda * sum + (1.0 - self.lambda) * max + self.eps * sum
    }
}

/// One UAV's route with base sentinels at both ends and prefix sums forward and backward,
/// so that segment costs in either direction are O(1).
#[derive(Clone, Debug)]
struct Route {
    nodes: Vec<usize>,
    fwd: Vec<f64>,
    bwd: Vec<f64>,
}

impl Route {
    fn new(inst: &Inst, u: usize, targets: &[usize]) -> Self {
        let mut nodes = Vec::with_capacity(targets.len() + 2);
        nodes.push(inst.n);
        nodes.extend_from_slice(targets);
        nodes.push(inst.n);
        let mut r = Self {
            nodes,
            fwd: Vec::new(),
            bwd: Vec::new(),
        };
        r.rebuild(inst, u);
        r
    }
    fn rebuild(&mut self, inst: &Inst, u: usize) {
        let len = self.nodes.len();
        self.fwd.clear();
        self.bwd.clear();
        self.fwd.push(0.0);
        self.bwd.push(0.0);
        for t in 1..len {
            let (a, b) = (self.nodes[t - 1], self.nodes[t]);
            self.fwd.push(self.fwd[t - 1] + inst.c(u, a, b));
            self.bwd.push(self.bwd[t - 1] + inst.c(u, b, a));
        }
    }
    #[inline]
    fn cost(&self) -> f64 {
        self.fwd[self.fwd.len() - 1]
    }
    /// Number of targets.
    #[inline]
    fn k(&self) -> usize {
        self.nodes.len() - 2
    }
    fn end(&self) -> usize {
        self.nodes.len() - 1
    }
}

#[derive(Clone, Debug)]
struct State {
    routes: Vec<Route>,
    /// (route, index in its `nodes`) of every target; route NONE while removed.
    pos: Vec<(usize, usize)>,
    sum: f64,
    /// The three largest route costs with their routes, for "max of the others" in O(1).
    top: [(f64, usize); 3],
}

impl State {
    fn new(inst: &Inst, routes: Vec<Route>) -> Self {
        let mut s = Self {
            routes,
            pos: vec![(NONE, 0); inst.n],
            sum: 0.0,
            top: [(0.0, NONE); 3],
        };
        for r in 0..s.routes.len() {
            s.index_route(r);
        }
        s.refresh();
        s
    }
    fn index_route(&mut self, r: usize) {
        let nodes = &self.routes[r].nodes;
        for t in 1..nodes.len() - 1 {
            self.pos[nodes[t]] = (r, t);
        }
    }
    fn refresh(&mut self) {
        self.sum = 0.0;
        self.top = [(f64::NEG_INFINITY, NONE); 3];
        for (r, route) in self.routes.iter().enumerate() {
            let c = route.cost();
            self.sum += c;
            if c > self.top[0].0 {
                self.top = [(c, r), self.top[0], self.top[1]];
            } else if c > self.top[1].0 {
                self.top = [self.top[0], (c, r), self.top[1]];
            } else if c > self.top[2].0 {
                self.top[2] = (c, r);
            }
        }
    }
    #[inline]
    fn max_excluding(&self, a: usize, b: usize) -> f64 {
        for &(c, r) in &self.top {
            if r != a && r != b {
                // NEG_INFINITY only when every route is excluded.
                return c.max(0.0);
            }
        }
        0.0
    }
    fn max(&self) -> f64 {
        self.top[0].0
    }
    fn objective(&self, inst: &Inst) -> f64 {
        inst.f(self.sum, self.max())
    }
    /// F' with route `a` costing `ca` and route `b` (or NONE) costing `cb`.
    #[inline]
    fn eval2(&self, inst: &Inst, a: usize, ca: f64, b: usize, cb: f64) -> f64 {
        let mut sum = self.sum - self.routes[a].cost() + ca;
        let mut max = self.max_excluding(a, b).max(ca);
        if b != NONE {
            sum += cb - self.routes[b].cost();
            max = max.max(cb);
        }
        inst.f(sum, max)
    }
    fn replace(&mut self, inst: &Inst, r: usize, nodes: Vec<usize>) {
        self.routes[r].nodes = nodes;
        self.routes[r].rebuild(inst, r);
        self.index_route(r);
    }
    fn assignment(&self) -> Assignment {
        Assignment {
            routes: self
                .routes
                .iter()
                .map(|r| r.nodes[1..r.nodes.len() - 1].to_vec())
                .collect(),
        }
    }
}

/// Cost under UAV `u` of the path through `nodes[a..=b]` of route `r` (forward or reversed),
/// edges only.
#[inline]
fn seg_cost(inst: &Inst, s: &State, u: usize, r: usize, a: usize, b: usize, rev: bool) -> f64 {
    let route = &s.routes[r];
    if inst.class[u] == inst.class[r] {
        return if rev {
            route.bwd[b] - route.bwd[a]
        } else {
            route.fwd[b] - route.fwd[a]
        };
    }
    let mut c = 0.0;
    for t in a..b {
        let (x, y) = (route.nodes[t], route.nodes[t + 1]);
        c += if rev {
            inst.c(u, y, x)
        } else {
            inst.c(u, x, y)
        };
    }
    c
}

/// Cost under UAV `u` of flying route `r`'s `nodes[t..]` to `u`'s exit.
#[inline]
fn tail_cost(inst: &Inst, s: &State, u: usize, r: usize, t: usize) -> f64 {
    let route = &s.routes[r];
    let end = route.end();
    if t >= end {
        return 0.0;
    }
    seg_cost(inst, s, u, r, t, end - 1, false) + inst.c(u, route.nodes[end - 1], inst.n)
}

struct Search<'a> {
    inst: &'a Inst,
    rng: ChaCha8Rng,
    work: u64,
    k_neigh: usize,
}

impl Search<'_> {
    fn tol(f: f64) -> f64 {
        1e-10 * (1.0 + f.abs())
    }

    /// Intra-route 2-opt (segment reversal, exact for asymmetric costs via the backward
    /// prefix sums). Applies the best reversal of route `r`; true if it improved.
    fn two_opt(&mut self, s: &mut State, r: usize) -> bool {
        let inst = self.inst;
        let route = &s.routes[r];
        let k = route.k();
        if k < 2 {
            return false;
        }
        let nd = &route.nodes;
        let mut best = -Self::tol(route.cost());
        let mut arg = None;
        for i in 1..k {
            let a = nd[i - 1];
            let b = nd[i];
            let base_ab = inst.c(r, a, b);
            for j in i + 1..=k {
                let (c, e) = (nd[j], nd[j + 1]);
                let delta = inst.c(r, a, c) + inst.c(r, b, e) - base_ab - inst.c(r, c, e)
                    + (route.bwd[j] - route.bwd[i])
                    - (route.fwd[j] - route.fwd[i]);
                if delta < best {
                    best = delta;
                    arg = Some((i, j));
                }
            }
        }
        self.work += (k * k / 2) as u64;
        if let Some((i, j)) = arg {
            let mut nodes = s.routes[r].nodes.clone();
            nodes[i..=j].reverse();
            s.replace(inst, r, nodes);
            s.refresh();
            true
        } else {
            false
        }
    }

    /// Tries the inter- and intra-route moves anchored at target `v`; applies the first
    /// that improves F'.
    fn moves_at(&mut self, s: &mut State, v: usize) -> Option<(usize, usize)> {
        let inst = self.inst;
        let cur = s.objective(inst);
        let thr = cur - Self::tol(cur);
        let (ra, i) = s.pos[v];
        let ka = s.routes[ra].k();
        let ca = s.routes[ra].cost();
        let kn = self.k_neigh.min(inst.order[v].len());

        // Relocate (inter) and or-opt (intra): segment nodes[i..i+len] of route ra.
        for len in 1..=3usize {
            if i + len - 1 > ka {
                break;
            }
            let an = &s.routes[ra].nodes;
            let (prev, next) = (an[i - 1], an[i + len]);
            let (sf, sl) = (an[i], an[i + len - 1]);
            let rem = inst.c(ra, prev, next)
                - inst.c(ra, prev, sf)
                - inst.c(ra, sl, next)
                - seg_cost(inst, s, ra, ra, i, i + len - 1, false);
            // Candidate insertion points (route, q): between nodes[q] and nodes[q+1].
            let mut cands: Vec<(usize, usize)> = Vec::with_capacity(4 * kn + 8);
            for &w in &inst.order[v][..kn] {
                let (rb, q) = s.pos[w as usize];
                cands.push((rb, q - 1));
                cands.push((rb, q));
            }
            if len > 1 {
                for &w in &inst.order[sl][..kn.min(inst.order[sl].len())] {
                    let (rb, q) = s.pos[w as usize];
                    cands.push((rb, q - 1));
                    cands.push((rb, q));
                }
            }
            for &u in inst.near_uavs[v].iter().take(4) {
                let u = u as usize;
                cands.push((u, 0));
                cands.push((u, s.routes[u].k()));
            }
            for (u, r) in s.routes.iter().enumerate() {
                if r.k() == 0 {
                    cands.push((u, 0));
                }
            }
            for (rb, q) in cands {
                if rb == NONE || (rb == ra && q + 1 >= i && q < i + len) {
                    continue;
                }
                let bn = &s.routes[rb].nodes;
                let (x, y) = (bn[q], bn[q + 1]);
                let int_f = seg_cost(inst, s, rb, ra, i, i + len - 1, false);
                let int_r = seg_cost(inst, s, rb, ra, i, i + len - 1, true);
                let base = inst.c(rb, x, y);
                for rev in [false, true] {
                    if rev && len == 1 {
                        continue;
                    }
                    self.work += 1;
                    let ins = if rev {
                        inst.c(rb, x, sl) + int_r + inst.c(rb, sf, y) - base
                    } else {
                        inst.c(rb, x, sf) + int_f + inst.c(rb, sl, y) - base
                    };
                    let f = if rb == ra {
                        s.eval2(inst, ra, ca + rem + ins, NONE, 0.0)
                    } else {
                        s.eval2(inst, ra, ca + rem, rb, s.routes[rb].cost() + ins)
                    };
                    if f < thr {
                        let mut seg: Vec<usize> = s.routes[ra].nodes[i..i + len].to_vec();
                        if rev {
                            seg.reverse();
                        }
                        if rb == ra {
                            let mut nodes = s.routes[ra].nodes.clone();
                            nodes.drain(i..i + len);
                            let q2 = if q >= i + len { q - len } else { q };
                            nodes.splice(q2 + 1..q2 + 1, seg);
                            s.replace(inst, ra, nodes);
                        } else {
                            let mut na = s.routes[ra].nodes.clone();
                            na.drain(i..i + len);
                            let mut nb = s.routes[rb].nodes.clone();
                            nb.splice(q + 1..q + 1, seg);
                            s.replace(inst, ra, na);
                            s.replace(inst, rb, nb);
                        }
                        s.refresh();
                        return Some((ra, rb));
                    }
                }
            }
        }

        // Swap / cross-exchange: segment [i, i+l1) of ra with a segment of rb next to a
        // neighbour w of v (so that v lands beside w).
        for l1 in 1..=3usize {
            if i + l1 - 1 > ka {
                break;
            }
            let an = &s.routes[ra].nodes;
            let (pa, na_) = (an[i - 1], an[i + l1]);
            let (s1f, s1l) = (an[i], an[i + l1 - 1]);
            let old_a = inst.c(ra, pa, s1f)
                + seg_cost(inst, s, ra, ra, i, i + l1 - 1, false)
                + inst.c(ra, s1l, na_);
            for wi in 0..kn {
                let w = inst.order[v][wi] as usize;
                let (rb, q) = s.pos[w];
                if rb == ra {
                    continue;
                }
                let kb = s.routes[rb].k();
                let cb = s.routes[rb].cost();
                for l2 in 1..=3usize {
                    for start in [q + 1, q.wrapping_sub(l2)] {
                        if start == 0 || start > kb || start + l2 - 1 > kb {
                            continue;
                        }
                        self.work += 1;
                        let bn = &s.routes[rb].nodes;
                        let (pb, nb_) = (bn[start - 1], bn[start + l2]);
                        let (s2f, s2l) = (bn[start], bn[start + l2 - 1]);
                        let old_b = inst.c(rb, pb, s2f)
                            + seg_cost(inst, s, rb, rb, start, start + l2 - 1, false)
                            + inst.c(rb, s2l, nb_);
                        let new_a = inst.c(ra, pa, s2f)
                            + seg_cost(inst, s, ra, rb, start, start + l2 - 1, false)
                            + inst.c(ra, s2l, na_);
                        let new_b = inst.c(rb, pb, s1f)
                            + seg_cost(inst, s, rb, ra, i, i + l1 - 1, false)
                            + inst.c(rb, s1l, nb_);
                        let f = s.eval2(inst, ra, ca - old_a + new_a, rb, cb - old_b + new_b);
                        if f < thr {
                            let seg1: Vec<usize> = s.routes[ra].nodes[i..i + l1].to_vec();
                            let seg2: Vec<usize> = s.routes[rb].nodes[start..start + l2].to_vec();
                            let mut na = s.routes[ra].nodes.clone();
                            na.splice(i..i + l1, seg2);
                            let mut nb = s.routes[rb].nodes.clone();
                            nb.splice(start..start + l2, seg1);
                            s.replace(inst, ra, na);
                            s.replace(inst, rb, nb);
                            s.refresh();
                            return Some((ra, rb));
                        }
                    }
                }
            }
        }

        // 2-opt* (tail exchange) creating the edge v → w or w → v.
        for wi in 0..kn {
            let w = inst.order[v][wi] as usize;
            let (rb, q) = s.pos[w];
            if rb == ra {
                continue;
            }
            self.work += 2;
            // v → w: A' = A[..=i] + B[q..], B' = B[..q] + A[i+1..].
            let new_a = s.routes[ra].fwd[i] + inst.c(ra, v, w) + tail_cost(inst, s, ra, rb, q);
            let bq = s.routes[rb].nodes[q - 1];
            let an1 = s.routes[ra].nodes[i + 1];
            let new_b =
                s.routes[rb].fwd[q - 1] + inst.c(rb, bq, an1) + tail_cost(inst, s, rb, ra, i + 1);
            if s.eval2(inst, ra, new_a, rb, new_b) < thr {
                let mut na = s.routes[ra].nodes[..=i].to_vec();
                na.extend_from_slice(&s.routes[rb].nodes[q..]);
                let mut nb = s.routes[rb].nodes[..q].to_vec();
                nb.extend_from_slice(&s.routes[ra].nodes[i + 1..]);
                s.replace(inst, ra, na);
                s.replace(inst, rb, nb);
                s.refresh();
                return Some((ra, rb));
            }
            // w → v: B' = B[..=q] + A[i..], A' = A[..i] + B[q+1..].
            let new_b = s.routes[rb].fwd[q] + inst.c(rb, w, v) + tail_cost(inst, s, rb, ra, i);
            let ai = s.routes[ra].nodes[i - 1];
            let bq1 = s.routes[rb].nodes[q + 1];
            let new_a =
                s.routes[ra].fwd[i - 1] + inst.c(ra, ai, bq1) + tail_cost(inst, s, ra, rb, q + 1);
            if s.eval2(inst, ra, new_a, rb, new_b) < thr {
                let mut nb = s.routes[rb].nodes[..=q].to_vec();
                nb.extend_from_slice(&s.routes[ra].nodes[i..]);
                let mut na = s.routes[ra].nodes[..i].to_vec();
                na.extend_from_slice(&s.routes[rb].nodes[q + 1..]);
                s.replace(inst, ra, na);
                s.replace(inst, rb, nb);
                s.refresh();
                return Some((ra, rb));
            }
        }
        None
    }

    /// Local search until no move improves F', scanning only targets whose route or a
    /// neighbour's route changed since they were last looked at.
    fn local_search(&mut self, s: &mut State, active: &mut [bool]) {
        let inst = self.inst;
        let mut order: Vec<usize> = (0..inst.n).collect();
        for _pass in 0..200 {
            if !active.iter().any(|&a| a) {
                return;
            }
            let mut scan = active.to_vec();
            active.fill(false);
            for r in 0..inst.m {
                if scan[r] {
                    while self.two_opt(s, r) {
                        active[r] = true;
                    }
                }
            }
            // A fresh order each pass, drawn from the seeded RNG.
            for t in (1..order.len()).rev() {
                let j = self.rng.random_range(0..=t);
                order.swap(t, j);
            }
            for &v in &order {
                let r = s.pos[v].0;
                let kn = self.k_neigh.min(inst.order[v].len());
                let look = scan[r]
                    || inst.order[v][..kn]
                        .iter()
                        .any(|&w| scan[s.pos[w as usize].0]);
                if !look {
                    continue;
                }
                if let Some((a, b)) = self.moves_at(s, v) {
                    for x in [a, b] {
                        if x != NONE {
                            active[x] = true;
                            scan[x] = true;
                        }
                    }
                }
            }
        }
    }

    /// Inserts each of `removed` (in that order) where F' grows least, skipping each
    /// position with probability 1 % ("blinks", SISR) to diversify.
    fn recreate(&mut self, s: &mut State, removed: &[usize], active: &mut [bool], blink: bool) {
        let inst = self.inst;
        for &v in removed {
            let mut best_f = f64::INFINITY;
            let mut best = (NONE, 0);
            for rb in 0..inst.m {
                let route = &s.routes[rb];
                let nd = &route.nodes;
                let mut best_d = f64::INFINITY;
                let mut best_q = 0;
                for q in 0..nd.len() - 1 {
                    if blink && self.rng.random::<u32>() % 100 == 0 {
                        continue;
                    }
                    let (x, y) = (nd[q], nd[q + 1]);
                    let dlt = inst.c(rb, x, v) + inst.c(rb, v, y) - inst.c(rb, x, y);
                    if dlt < best_d {
                        best_d = dlt;
                        best_q = q;
                    }
                }
                self.work += nd.len() as u64;
                if best_d.is_finite() {
                    let f = s.eval2(inst, rb, route.cost() + best_d, NONE, 0.0);
                    if f < best_f {
                        best_f = f;
                        best = (rb, best_q);
                    }
                }
            }
            let (rb, q) = if best.0 == NONE { (0, 0) } else { best };
            let mut nodes = s.routes[rb].nodes.clone();
            nodes.insert(q + 1, v);
            s.replace(inst, rb, nodes);
            s.refresh();
            active[rb] = true;
        }
    }

    /// SISR-style ruin: strings of consecutive targets from several routes near a seed
    /// target. With a max term, half the seeds come from the longest route.
    fn ruin(&mut self, s: &mut State, opts: &HeuristicOptions, active: &mut [bool]) -> Vec<usize> {
        let inst = self.inst;
        let n = inst.n;
        let nonempty = s.routes.iter().filter(|r| r.k() > 0).count().max(1);
        let avg_len = n as f64 / nonempty as f64;
        let ls_max = (opts.max_string as f64).min(avg_len).max(1.0);
        // Now and then a large ruin: moving the border between routes (which decides the
        // max) needs many targets to change route at once.
        let mean = if self.rng.random::<f64>() < opts.big_ruin_share {
            opts.mean_removed * 3.5
        } else {
            opts.mean_removed
        };
        let ks_max = (4.0 * mean / (1.0 + ls_max) - 1.0).max(1.0);
        let ks = (self.rng.random_range(1.0..ks_max + 1.0) as usize).max(1);
        let longest = s.top[0].1;
        let seed = if inst.lambda < 1.0 && self.rng.random::<bool>() && s.routes[longest].k() > 0 {
            let k = s.routes[longest].k();
            s.routes[longest].nodes[self.rng.random_range(1..=k)]
        } else {
            self.rng.random_range(0..n)
        };
        let mut removed = Vec::new();
        let mut ruined = Vec::new();
        let candidates = std::iter::once(seed).chain(inst.order[seed].iter().map(|&x| x as usize));
        for c in candidates {
            if ruined.len() >= ks {
                break;
            }
            let (r, _) = s.pos[c];
            if r == NONE || ruined.contains(&r) {
                continue;
            }
            let k = s.routes[r].k();
            let l_max = ls_max.min(k as f64);
            let l = (self.rng.random_range(1.0..l_max + 1.0) as usize).clamp(1, k);
            let q = s.pos[c].1;
            let lo = q.saturating_sub(l - 1).max(1);
            let hi = q.min(k - l + 1);
            let start = if hi > lo {
                self.rng.random_range(lo..=hi)
            } else {
                lo
            };
            let mut nodes = s.routes[r].nodes.clone();
            for &t in &nodes[start..start + l] {
                s.pos[t] = (NONE, 0);
                removed.push(t);
            }
            nodes.drain(start..start + l);
            s.replace(inst, r, nodes);
            ruined.push(r);
            active[r] = true;
        }
        s.refresh();
        self.work += n as u64;
        removed
    }

    /// Greedy insertion (farthest from the bases first, or in random order with blinks for
    /// the later starts) followed by local search.
    fn construct(&mut self, randomised: bool) -> State {
        let inst = self.inst;
        let empty: Vec<Route> = (0..inst.m).map(|u| Route::new(inst, u, &[])).collect();
        let mut s = State::new(inst, empty);
        let mut active = vec![true; inst.m];
        let mut all: Vec<usize> = (0..inst.n).collect();
        if randomised {
            for t in (1..all.len()).rev() {
                let j = self.rng.random_range(0..=t);
                all.swap(t, j);
            }
        } else {
            all.sort_by(|&a, &b| inst.base_dist[b].total_cmp(&inst.base_dist[a]));
        }
        self.recreate(&mut s, &all, &mut active, randomised);
        active.fill(true);
        self.local_search(&mut s, &mut active);
        s
    }

    fn sort_removed(&mut self, removed: &mut [usize]) {
        let inst = self.inst;
        match self.rng.random_range(0..10u32) {
            0..=3 => {
                for t in (1..removed.len()).rev() {
                    let j = self.rng.random_range(0..=t);
                    removed.swap(t, j);
                }
            }
            4..=7 => removed.sort_by(|&a, &b| inst.base_dist[b].total_cmp(&inst.base_dist[a])),
            _ => removed.sort_by(|&a, &b| inst.base_dist[a].total_cmp(&inst.base_dist[b])),
        }
    }
}

/// Runs the heuristic. Never fails: with forbidden edges it may return an assignment that
/// uses one (when it found no feasible one); [`Problem::evaluate`] tells.
pub fn solve_heuristic(p: &Problem, opts: &HeuristicOptions) -> HeuristicResult {
    let start = Instant::now();
    let inst = Inst::new(p, opts.tie_break.max(0.0));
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

    let real = |s: &State| (p.combine(s.sum, s.max()), s.sum);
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
