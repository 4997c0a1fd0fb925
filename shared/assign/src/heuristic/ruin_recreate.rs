//! Ruin and recreate: SISR-style string removals near a seed target, greedy re-insertion
//! with blinks, and the greedy construction of a first solution.

use super::HeuristicOptions;
use super::moves::Search;
use super::routes::{NONE, Route, Solution};
use rand::Rng;

impl Search<'_> {
    /// Inserts each of `removed` (in that order) where F' grows least, skipping each
    /// position with probability 1 % ("blinks", SISR) to diversify.
    pub(super) fn recreate(
        &mut self,
        s: &mut Solution,
        removed: &[usize],
        active: &mut [bool],
        blink: bool,
    ) {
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
                    let dlt = inst.cost(rb, x, v) + inst.cost(rb, v, y) - inst.cost(rb, x, y);
                    if dlt < best_d {
                        best_d = dlt;
                        best_q = q;
                    }
                }
                self.work += nd.len() as u64;
                if best_d.is_finite() {
                    let f = s.objective_after(inst, rb, route.cost() + best_d, NONE, 0.0);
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
    pub(super) fn ruin(
        &mut self,
        s: &mut Solution,
        opts: &HeuristicOptions,
        active: &mut [bool],
    ) -> Vec<usize> {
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
    pub(super) fn construct(&mut self, randomised: bool) -> Solution {
        let inst = self.inst;
        let empty: Vec<Route> = (0..inst.m).map(|u| Route::new(inst, u, &[])).collect();
        let mut s = Solution::new(inst, empty);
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

    pub(super) fn sort_removed(&mut self, removed: &mut [usize]) {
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
