//! A solution under search: routes with base sentinels and prefix sums in both directions
//! (segment costs in O(1)), where each target lies, Σ and the three longest routes (so that
//! F' after a move on two routes is O(1)).

// Index loops walk several parallel arrays (nodes, prefix sums) at once; iterators would
// hide the offsets that the move formulas are written in.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use super::instance::Instance;
use crate::problem::Assignment;

/// "No route": a removed target's route, or the second route of a one-route move.
pub(super) const NONE: usize = usize::MAX;

/// One UAV's route with base sentinels at both ends and prefix sums forward and backward,
/// so that segment costs in either direction are O(1).
#[derive(Clone, Debug)]
pub(super) struct Route {
    pub(super) nodes: Vec<usize>,
    pub(super) fwd: Vec<f64>,
    pub(super) bwd: Vec<f64>,
}

impl Route {
    pub(super) fn new(inst: &Instance, u: usize, targets: &[usize]) -> Self {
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
    pub(super) fn rebuild(&mut self, inst: &Instance, u: usize) {
        let len = self.nodes.len();
        self.fwd.clear();
        self.bwd.clear();
        self.fwd.push(0.0);
        self.bwd.push(0.0);
        for t in 1..len {
            let (a, b) = (self.nodes[t - 1], self.nodes[t]);
            self.fwd.push(self.fwd[t - 1] + inst.cost(u, a, b));
            self.bwd.push(self.bwd[t - 1] + inst.cost(u, b, a));
        }
    }
    #[inline]
    pub(super) fn cost(&self) -> f64 {
        self.fwd[self.fwd.len() - 1]
    }
    /// Number of targets.
    #[inline]
    pub(super) fn k(&self) -> usize {
        self.nodes.len() - 2
    }
    pub(super) fn end(&self) -> usize {
        self.nodes.len() - 1
    }
}

#[derive(Clone, Debug)]
pub(super) struct Solution {
    pub(super) routes: Vec<Route>,
    /// (route, index in its `nodes`) of every target; route NONE while removed.
    pub(super) pos: Vec<(usize, usize)>,
    pub(super) sum: f64,
    /// The three largest route costs with their routes, for "max of the others" in O(1).
    pub(super) top: [(f64, usize); 3],
}

impl Solution {
    pub(super) fn new(inst: &Instance, routes: Vec<Route>) -> Self {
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
    pub(super) fn index_route(&mut self, r: usize) {
        let nodes = &self.routes[r].nodes;
        for t in 1..nodes.len() - 1 {
            self.pos[nodes[t]] = (r, t);
        }
    }
    pub(super) fn refresh(&mut self) {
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
    pub(super) fn max_excluding(&self, a: usize, b: usize) -> f64 {
        for &(c, r) in &self.top {
            if r != a && r != b {
                // NEG_INFINITY only when every route is excluded.
                return c.max(0.0);
            }
        }
        0.0
    }
    pub(super) fn max(&self) -> f64 {
        self.top[0].0
    }
    pub(super) fn objective(&self, inst: &Instance) -> f64 {
        inst.objective(self.sum, self.max())
    }
    /// F' after a move that leaves route `a` costing `ca` and route `b` (or NONE) costing
    /// `cb`, every other route as it is.
    #[inline]
    pub(super) fn objective_after(
        &self,
        inst: &Instance,
        a: usize,
        ca: f64,
        b: usize,
        cb: f64,
    ) -> f64 {
        let mut sum = self.sum - self.routes[a].cost() + ca;
        let mut max = self.max_excluding(a, b).max(ca);
        if b != NONE {
            sum += cb - self.routes[b].cost();
            max = max.max(cb);
        }
        inst.objective(sum, max)
    }
    pub(super) fn replace(&mut self, inst: &Instance, r: usize, nodes: Vec<usize>) {
        self.routes[r].nodes = nodes;
        self.routes[r].rebuild(inst, r);
        self.index_route(r);
    }
    pub(super) fn assignment(&self) -> Assignment {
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
pub(super) fn seg_cost(
    inst: &Instance,
    s: &Solution,
    u: usize,
    r: usize,
    a: usize,
    b: usize,
    rev: bool,
) -> f64 {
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
            inst.cost(u, y, x)
        } else {
            inst.cost(u, x, y)
        };
    }
    c
}

/// Cost under UAV `u` of flying route `r`'s `nodes[t..]` to `u`'s exit.
#[inline]
pub(super) fn tail_cost(inst: &Instance, s: &Solution, u: usize, r: usize, t: usize) -> f64 {
    let route = &s.routes[r];
    let end = route.end();
    if t >= end {
        return 0.0;
    }
    seg_cost(inst, s, u, r, t, end - 1, false) + inst.cost(u, route.nodes[end - 1], inst.n)
}
