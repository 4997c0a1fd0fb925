//! The instance as the search sees it: costs per UAV in one flat matrix each, forbidden
//! edges as a large finite penalty, neighbour lists, and F' (F plus a tiny Σ tie-break).

// Index loops walk several parallel arrays (nodes, prefix sums) at once; iterators would
// hide the offsets that the move formulas are written in.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use crate::problem::Problem;

/// The instance as the search sees it: forbidden edges become a large finite penalty, so
/// that the search can pass through infeasible states and still compare them.
pub(super) struct Instance {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) w: usize,
    pub(super) lambda: f64,
    pub(super) eps: f64,
    pub(super) d: Vec<Vec<f64>>,
    /// UAVs with equal target → target blocks share a class, letting segment costs be
    /// reused from prefix sums across routes.
    pub(super) class: Vec<usize>,
    /// Per target, the other targets from nearest to farthest.
    pub(super) order: Vec<Vec<u32>>,
    /// Per target, UAVs sorted by entry + exit cost to it (the "near base" routes).
    pub(super) near_uavs: Vec<Vec<u32>>,
    /// Per target, how far it is from the bases (mean over UAVs of entry + exit).
    pub(super) base_dist: Vec<f64>,
    /// Cost of a forbidden edge.
    pub(super) big: f64,
    /// Mean allowed edge cost.
    pub(super) mean_cost: f64,
}

impl Instance {
    pub(super) fn new(p: &Problem, tie_break: f64) -> Self {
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
    /// Cost of the edge a → b under UAV u (node n is the base: entry or exit).
    pub(super) fn cost(&self, u: usize, a: usize, b: usize) -> f64 {
        self.d[u][a * self.w + b]
    }

    #[inline]
    /// F' of a solution with route costs summing to `sum` and the longest `max`.
    pub(super) fn objective(&self, sum: f64, max: f64) -> f64 {
        self.lambda * sum + (1.0 - self.lambda) * max + self.eps * sum
    }
}
