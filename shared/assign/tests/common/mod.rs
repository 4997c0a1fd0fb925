//! Shared test helpers: seeded random instances and an independent brute-force oracle
//! (every assignment of targets to UAVs × every visiting order), written without any of the
//! crate's solver code so that it can check them.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavmp_assign::{Problem, UavCosts};

/// Random asymmetric instance; each edge is forbidden with probability `p_forbid`.
pub fn random_instance(seed: u64, m: usize, n: usize, lambda: f64, p_forbid: f64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cost = |rng: &mut ChaCha8Rng| {
        if rng.random::<f64>() < p_forbid {
            None
        } else {
            Some((rng.random_range(1.0..100.0f64) * 4.0).round() / 4.0)
        }
    };
    let uavs: Vec<UavCosts> = (0..m)
        .map(|_| UavCosts {
            entry_to_target: (0..n).map(|_| cost(&mut rng)).collect(),
            target_to_exit: (0..n).map(|_| cost(&mut rng)).collect(),
            entry_to_exit: cost(&mut rng),
            target_to_target: (0..n)
                .map(|_| (0..n).map(|_| cost(&mut rng)).collect())
                .collect(),
        })
        .collect();
    // A random instance may be hopeless; callers retry with the next seed.
    Problem::new(lambda, n, &uavs)
        .unwrap_or_else(|_| random_instance(seed + 1_000_003, m, n, lambda, p_forbid))
}

/// Euclidean-like instance: targets and per-UAV bases in the plane, plus a per-UAV
/// asymmetric perturbation.
pub fn planar_instance(seed: u64, m: usize, n: usize, lambda: f64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pts: Vec<(f64, f64)> = (0..n)
        .map(|_| (rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)))
        .collect();
    let uavs: Vec<UavCosts> = (0..m)
        .map(|_| {
            let e = (rng.random_range(0.0..100.0), rng.random_range(0.0..100.0));
            let x = (rng.random_range(0.0..100.0), rng.random_range(0.0..100.0));
            let mut d = |a: (f64, f64), b: (f64, f64)| {
                ((a.0 - b.0).hypot(a.1 - b.1)) * rng.random_range(1.0..1.1)
            };
            UavCosts {
                entry_to_target: pts.iter().map(|&p| Some(d(e, p))).collect(),
                target_to_exit: pts.iter().map(|&p| Some(d(p, x))).collect(),
                entry_to_exit: Some(d(e, x)),
                target_to_target: pts
                    .iter()
                    .map(|&a| pts.iter().map(|&b| Some(d(a, b))).collect())
                    .collect(),
            }
        })
        .collect();
    Problem::new(lambda, n, &uavs).expect("planar instance is valid")
}

fn route_cost(p: &Problem, u: usize, order: &[usize]) -> f64 {
    let base = p.n_targets();
    let mut prev = base;
    let mut c = 0.0;
    for &t in order {
        c += p.cost(u, prev, t);
        prev = t;
    }
    c + p.cost(u, prev, base)
}

fn best_order(p: &Problem, u: usize, set: &mut Vec<usize>, k: usize, best: &mut f64) {
    // Heap's-like recursion over all permutations of set[k..].
    if k == set.len() {
        *best = best.min(route_cost(p, u, set));
        return;
    }
    for i in k..set.len() {
        set.swap(k, i);
        best_order(p, u, set, k + 1, best);
        set.swap(k, i);
    }
}

/// Optimal F by brute force, `None` when nothing is feasible.
pub fn brute_force(p: &Problem) -> Option<f64> {
    let (m, n) = (p.n_uavs(), p.n_targets());
    let mut owner = vec![0usize; n];
    let mut best = f64::INFINITY;
    loop {
        let mut sum = 0.0;
        let mut max = 0.0f64;
        for u in 0..m {
            let mut set: Vec<usize> = (0..n).filter(|&j| owner[j] == u).collect();
            let mut c = f64::INFINITY;
            best_order(p, u, &mut set, 0, &mut c);
            sum += c;
            max = max.max(c);
        }
        let f = p.lambda() * sum + (1.0 - p.lambda()) * max;
        if f < best {
            best = f;
        }
        // Next assignment in base m.
        let mut i = 0;
        while i < n {
            owner[i] += 1;
            if owner[i] < m {
                break;
            }
            owner[i] = 0;
            i += 1;
        }
        if i == n {
            break;
        }
    }
    best.is_finite().then_some(best)
}

/// F recomputed from routes with nothing but the cost accessor, checking the partition.
pub fn independent_objective(p: &Problem, routes: &[Vec<usize>]) -> f64 {
    assert_eq!(routes.len(), p.n_uavs());
    let mut seen = vec![0; p.n_targets()];
    for r in routes {
        for &t in r {
            seen[t] += 1;
        }
    }
    assert!(seen.iter().all(|&c| c == 1), "not a partition: {routes:?}");
    let costs: Vec<f64> = routes
        .iter()
        .enumerate()
        .map(|(u, r)| route_cost(p, u, r))
        .collect();
    let sum: f64 = costs.iter().sum();
    let max = costs.iter().copied().fold(0.0, f64::max);
    p.lambda() * sum + (1.0 - p.lambda()) * max
}

pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}
