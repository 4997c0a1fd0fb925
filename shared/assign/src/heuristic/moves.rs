//! The local search: intra-route 2-opt, relocate / or-opt, swap / cross-exchange and 2-opt*
//! moves anchored at a target, each judged on F' predicted in O(1) from the two routes it
//! changes; the first improving move is applied.

// Index loops walk several parallel arrays (nodes, prefix sums) at once; iterators would
// hide the offsets that the move formulas are written in.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use super::instance::Instance;
use super::routes::{NONE, Solution, seg_cost, tail_cost};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A move applied: the routes it changed (the second NONE for a move within one route) and
/// F' as the move predicted it before it was made.
pub(super) struct Moved {
    pub(super) routes: (usize, usize),
    pub(super) predicted: f64,
}

pub(super) struct Search<'a> {
    pub(super) inst: &'a Instance,
    pub(super) rng: ChaCha8Rng,
    pub(super) work: u64,
    pub(super) k_neigh: usize,
}

impl Search<'_> {
    pub(super) fn tol(f: f64) -> f64 {
        1e-10 * (1.0 + f.abs())
    }

    /// Intra-route 2-opt (segment reversal, exact for asymmetric costs via the backward
    /// prefix sums). Applies the best reversal of route `r` if it shortens the route; the
    /// route's predicted new cost.
    pub(super) fn two_opt(&mut self, s: &mut Solution, r: usize) -> Option<f64> {
        let inst = self.inst;
        let route = &s.routes[r];
        let k = route.k();
        if k < 2 {
            return None;
        }
        let nd = &route.nodes;
        let mut best = -Self::tol(route.cost());
        let mut arg = None;
        for i in 1..k {
            let a = nd[i - 1];
            let b = nd[i];
            let base_ab = inst.cost(r, a, b);
            for j in i + 1..=k {
                let (c, e) = (nd[j], nd[j + 1]);
                let delta = inst.cost(r, a, c) + inst.cost(r, b, e) - base_ab - inst.cost(r, c, e)
                    + (route.bwd[j] - route.bwd[i])
                    - (route.fwd[j] - route.fwd[i]);
                if delta < best {
                    best = delta;
                    arg = Some((i, j));
                }
            }
        }
        self.work += (k * k / 2) as u64;
        let (i, j) = arg?;
        let predicted = s.routes[r].cost() + best;
        let mut nodes = s.routes[r].nodes.clone();
        nodes[i..=j].reverse();
        s.replace(inst, r, nodes);
        s.refresh();
        Some(predicted)
    }

    /// Tries the inter- and intra-route moves anchored at target `v`; applies the first
    /// that improves F'.
    pub(super) fn moves_at(&mut self, s: &mut Solution, v: usize) -> Option<Moved> {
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
            let rem = inst.cost(ra, prev, next)
                - inst.cost(ra, prev, sf)
                - inst.cost(ra, sl, next)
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
                let base = inst.cost(rb, x, y);
                for rev in [false, true] {
                    if rev && len == 1 {
                        continue;
                    }
                    self.work += 1;
                    let ins = if rev {
                        inst.cost(rb, x, sl) + int_r + inst.cost(rb, sf, y) - base
                    } else {
                        inst.cost(rb, x, sf) + int_f + inst.cost(rb, sl, y) - base
                    };
                    let f = if rb == ra {
                        s.objective_after(inst, ra, ca + rem + ins, NONE, 0.0)
                    } else {
                        s.objective_after(inst, ra, ca + rem, rb, s.routes[rb].cost() + ins)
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
                        return Some(Moved {
                            routes: (ra, rb),
                            predicted: f,
                        });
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
            let old_a = inst.cost(ra, pa, s1f)
                + seg_cost(inst, s, ra, ra, i, i + l1 - 1, false)
                + inst.cost(ra, s1l, na_);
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
                        let old_b = inst.cost(rb, pb, s2f)
                            + seg_cost(inst, s, rb, rb, start, start + l2 - 1, false)
                            + inst.cost(rb, s2l, nb_);
                        let new_a = inst.cost(ra, pa, s2f)
                            + seg_cost(inst, s, ra, rb, start, start + l2 - 1, false)
                            + inst.cost(ra, s2l, na_);
                        let new_b = inst.cost(rb, pb, s1f)
                            + seg_cost(inst, s, rb, ra, i, i + l1 - 1, false)
                            + inst.cost(rb, s1l, nb_);
                        let f =
                            s.objective_after(inst, ra, ca - old_a + new_a, rb, cb - old_b + new_b);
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
                            return Some(Moved {
                                routes: (ra, rb),
                                predicted: f,
                            });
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
            let new_a = s.routes[ra].fwd[i] + inst.cost(ra, v, w) + tail_cost(inst, s, ra, rb, q);
            let bq = s.routes[rb].nodes[q - 1];
            let an1 = s.routes[ra].nodes[i + 1];
            let new_b = s.routes[rb].fwd[q - 1]
                + inst.cost(rb, bq, an1)
                + tail_cost(inst, s, rb, ra, i + 1);
            let f = s.objective_after(inst, ra, new_a, rb, new_b);
            if f < thr {
                let mut na = s.routes[ra].nodes[..=i].to_vec();
                na.extend_from_slice(&s.routes[rb].nodes[q..]);
                let mut nb = s.routes[rb].nodes[..q].to_vec();
                nb.extend_from_slice(&s.routes[ra].nodes[i + 1..]);
                s.replace(inst, ra, na);
                s.replace(inst, rb, nb);
                s.refresh();
                return Some(Moved {
                    routes: (ra, rb),
                    predicted: f,
                });
            }
            // w → v: B' = B[..=q] + A[i..], A' = A[..i] + B[q+1..].
            let new_b = s.routes[rb].fwd[q] + inst.cost(rb, w, v) + tail_cost(inst, s, rb, ra, i);
            let ai = s.routes[ra].nodes[i - 1];
            let bq1 = s.routes[rb].nodes[q + 1];
            let new_a = s.routes[ra].fwd[i - 1]
                + inst.cost(ra, ai, bq1)
                + tail_cost(inst, s, ra, rb, q + 1);
            let f = s.objective_after(inst, ra, new_a, rb, new_b);
            if f < thr {
                let mut nb = s.routes[rb].nodes[..=q].to_vec();
                nb.extend_from_slice(&s.routes[ra].nodes[i..]);
                let mut na = s.routes[ra].nodes[..i].to_vec();
                na.extend_from_slice(&s.routes[rb].nodes[q + 1..]);
                s.replace(inst, ra, na);
                s.replace(inst, rb, nb);
                s.refresh();
                return Some(Moved {
                    routes: (ra, rb),
                    predicted: f,
                });
            }
        }
        None
    }

    /// Local search until no move improves F', scanning only targets whose route or a
    /// neighbour's route changed since they were last looked at.
    pub(super) fn local_search(&mut self, s: &mut Solution, active: &mut [bool]) {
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
                    while self.two_opt(s, r).is_some() {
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
                if let Some(Moved {
                    routes: (a, b),
                    predicted,
                }) = self.moves_at(s, v)
                {
                    debug_assert!(
                        (predicted - s.objective(inst)).abs() <= 1e-9 * (1.0 + predicted.abs()),
                        "a move predicted F' {predicted}, made {}",
                        s.objective(inst)
                    );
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heuristic::routes::Route;
    use crate::problem::{Problem, UavCosts};
    use proptest::prelude::{ProptestConfig, TestCaseError, any, prop_assert, proptest};
    use rand::SeedableRng;

    /// A random instance: m UAVs, n targets, asymmetric costs in [1, 100), every other UAV
    /// a copy of the first (to exercise the shared prefix sums), λ in [0, 1].
    fn instance(m: usize, n: usize, lambda: f64, seed: u64) -> Problem {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let costs = |rng: &mut ChaCha8Rng| UavCosts {
            entry_to_target: (0..n).map(|_| Some(rng.random_range(1.0..100.0))).collect(),
            target_to_exit: (0..n).map(|_| Some(rng.random_range(1.0..100.0))).collect(),
            entry_to_exit: Some(rng.random_range(1.0..100.0)),
            target_to_target: (0..n)
                .map(|a| {
                    (0..n)
                        .map(|b| (a != b).then(|| rng.random_range(1.0..100.0)))
                        .collect()
                })
                .collect(),
        };
        let first = costs(&mut rng);
        let uavs: Vec<UavCosts> = (0..m)
            .map(|u| {
                if u % 2 == 1 {
                    first.clone()
                } else {
                    costs(&mut rng)
                }
            })
            .collect();
        Problem::new(lambda, n, &uavs).expect("a valid instance")
    }

    /// F' of the solution's routes computed from nothing but their node lists.
    fn recomputed(inst: &Instance, s: &Solution) -> f64 {
        let routes: Vec<Route> = s
            .routes
            .iter()
            .enumerate()
            .map(|(u, r)| Route::new(inst, u, &r.nodes[1..r.nodes.len() - 1]))
            .collect();
        Solution::new(inst, routes).objective(inst)
    }

    /// Runs 2-opt and every move anchored at every target, round after round, from a random
    /// first solution, checking each applied move's prediction against the recomputed
    /// routes; the number of moves applied.
    fn check_moves(m: usize, n: usize, lambda: f64, seed: u64) -> Result<usize, TestCaseError> {
        let p = instance(m, n, lambda, seed);
        let inst = Instance::new(&p, 1e-3);
        let mut search = Search {
            inst: &inst,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 1),
            work: 0,
            k_neigh: 5,
        };
        // Targets dealt to random routes in random order.
        let mut lists = vec![Vec::new(); m];
        for t in 0..n {
            lists[search.rng.random_range(0..m)].push(t);
        }
        let routes = lists
            .iter()
            .enumerate()
            .map(|(u, l)| Route::new(&inst, u, l))
            .collect();
        let mut s = Solution::new(&inst, routes);
        let mut applied = 0;
        for _round in 0..20 {
            let mut any = false;
            for r in 0..m {
                if let Some(cost) = search.two_opt(&mut s, r) {
                    let nodes = &s.routes[r].nodes;
                    let fresh = Route::new(&inst, r, &nodes[1..nodes.len() - 1]);
                    prop_assert!((cost - fresh.cost()).abs() <= 1e-9 * (1.0 + cost.abs()));
                    applied += 1;
                    any = true;
                }
            }
            for v in 0..n {
                let before = s.objective(&inst);
                if let Some(mv) = search.moves_at(&mut s, v) {
                    let f = recomputed(&inst, &s);
                    prop_assert!(
                        (mv.predicted - f).abs() <= 1e-9 * (1.0 + f.abs()),
                        "predicted {} recomputed {} (routes {:?})",
                        mv.predicted,
                        f,
                        mv.routes
                    );
                    prop_assert!(f < before, "a move made F' worse: {before} → {f}");
                    applied += 1;
                    any = true;
                }
            }
            if !any {
                break;
            }
        }
        Ok(applied)
    }

    proptest! {
        // A fixed seed: the same 96 cases on every run.
        #![proptest_config(ProptestConfig {
            cases: 96,
            rng_seed: proptest::test_runner::RngSeed::Fixed(20261217),
            ..ProptestConfig::default()
        })]

        /// Every move the local search applies predicted F' (2-opt: the route's cost)
        /// exactly as it comes out when recomputed from the routes' node lists.
        #[test]
        fn each_move_predicts_the_objective_it_makes(
            m in 1usize..5,
            n in 1usize..14,
            lambda in 0.0f64..=1.0,
            seed in any::<u64>(),
        ) {
            check_moves(m, n, lambda, seed)?;
        }
    }

    /// The property above is not vacuous: on a fixed instance many moves are applied.
    #[test]
    fn the_move_check_sees_moves() {
        let applied = check_moves(3, 12, 0.5, 7).unwrap();
        assert!(applied >= 5, "only {applied} moves applied");
    }
}
