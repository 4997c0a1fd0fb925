//! The heuristic against the exact optimum on small instances (λ ∈ {0, 0.5, 1}), its
//! answers re-evaluated independently, reproducibility for a fixed seed, and `solve`.

mod common;
use common::*;
use uavmp_assign::*;

fn iters(n: u64, seed: u64) -> HeuristicOptions {
    HeuristicOptions {
        seed,
        time_limit_s: 60.0,
        iterations: Some(n),
        work_per_second: None,
        ..Default::default()
    }
}

#[test]
fn heuristic_finds_the_exact_optimum_on_small_instances() {
    let mut misses = Vec::new();
    let mut total = 0;
    for seed in 0..40u64 {
        let m = 1 + (seed % 4) as usize;
        let n = 3 + (seed % 7) as usize;
        for &lambda in &[0.0, 0.5, 1.0] {
            let p = if seed % 2 == 0 {
                random_instance(seed, m, n, lambda, 0.0)
            } else {
                planar_instance(seed, m, n, lambda)
            };
            let ex = solve_exact(&p, &ExactOptions::default()).unwrap();
            let h = solve_heuristic(&p, &iters(300, seed));
            let f = independent_objective(&p, &h.assignment.routes);
            assert!(f >= ex.objective - 1e-9);
            total += 1;
            if !close(f, ex.objective) {
                misses.push((seed, lambda, f, ex.objective));
            }
        }
    }
    assert!(
        misses.is_empty(),
        "{} of {total} missed: {misses:?}",
        misses.len()
    );
}

#[test]
fn heuristic_respects_forbidden_edges() {
    for seed in 300..330u64 {
        let p = random_instance(seed, 3, 7, 0.5, 0.3);
        let h = solve_heuristic(&p, &iters(300, seed));
        match solve_exact(&p, &ExactOptions::default()) {
            Ok(ex) => {
                let ev = p
                    .evaluate(&h.assignment)
                    .expect("heuristic found a feasible answer");
                assert!(close(ev.objective, ex.objective), "seed {seed}");
            }
            Err(ExactError::Infeasible) => assert!(p.evaluate(&h.assignment).is_err()),
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn heuristic_edge_cases() {
    // More UAVs than targets, one UAV, no targets.
    for &(m, n) in &[(6usize, 3usize), (1, 9), (4, 0), (10, 1)] {
        for &lambda in &[0.0, 0.5, 1.0] {
            let p = planar_instance(5, m, n, lambda);
            let h = solve_heuristic(&p, &iters(200, 1));
            let f = independent_objective(&p, &h.assignment.routes);
            let ex = solve_exact(&p, &ExactOptions::default()).unwrap();
            assert!(close(f, ex.objective), "m {m} n {n} λ {lambda}");
        }
    }
}

#[test]
fn same_seed_same_answer() {
    let p = planar_instance(42, 5, 40, 0.5);
    let a = solve_heuristic(&p, &iters(150, 9));
    let b = solve_heuristic(&p, &iters(150, 9));
    assert_eq!(a.assignment, b.assignment);
    assert!(a.reproducible);
    // The default (work budget) is reproducible too when the budget, not the clock, binds.
    let o = HeuristicOptions {
        seed: 3,
        time_limit_s: 1000.0,
        work_per_second: Some(2e3),
        ..Default::default()
    };
    let a = solve_heuristic(&p, &o);
    let b = solve_heuristic(&p, &o);
    assert_eq!(a.stop, StopReason::WorkBudget);
    assert_eq!(a.assignment, b.assignment);
}

#[test]
fn solve_picks_exact_when_small_and_reports_it() {
    let p = planar_instance(1, 3, 8, 0.5);
    let s = solve(&p, &SolveOptions::new(5.0, 1)).unwrap();
    assert!(s.proven_optimal);
    assert_eq!(s.method, Method::Exact);
    assert!(close(s.evaluation.objective, brute_force(&p).unwrap()));

    let p = planar_instance(1, 3, 0, 0.5);
    let s = solve(&p, &SolveOptions::new(5.0, 1)).unwrap();
    assert!(s.proven_optimal);
    assert_eq!(s.method, Method::Trivial);

    let p = planar_instance(1, 4, 30, 0.5);
    let mut o = SolveOptions::new(60.0, 1);
    o.heuristic.iterations = Some(100);
    let s = solve(&p, &o).unwrap();
    assert!(!s.proven_optimal);
    assert_eq!(s.method, Method::Heuristic);
    assert!(close(
        s.evaluation.objective,
        independent_objective(&p, &s.assignment.routes)
    ));
}

#[test]
fn min_sum_and_min_max_differ_heuristic() {
    // See tests/exact.rs: two targets at (10, 0) and (0, 10), base at the origin.
    let pts = [(10.0f64, 0.0f64), (0.0, 10.0)];
    let d = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let u = UavCosts {
        entry_to_target: pts.iter().map(|&p| Some(d((0.0, 0.0), p))).collect(),
        target_to_exit: pts.iter().map(|&p| Some(d(p, (0.0, 0.0)))).collect(),
        entry_to_exit: Some(0.0),
        target_to_target: pts
            .iter()
            .map(|&a| pts.iter().map(|&b| Some(d(a, b))).collect())
            .collect(),
    };
    let sum = Problem::new(1.0, 2, &[u.clone(), u.clone()]).unwrap();
    let max = Problem::new(0.0, 2, &[u.clone(), u]).unwrap();
    let hs = solve_heuristic(&sum, &iters(50, 1));
    let hm = solve_heuristic(&max, &iters(50, 1));
    assert!(close(
        independent_objective(&sum, &hs.assignment.routes),
        20.0 + 200f64.sqrt()
    ));
    assert!(close(
        independent_objective(&max, &hm.assignment.routes),
        20.0
    ));
}

#[test]
fn uavs_sharing_target_costs_but_not_bases() {
    // Same target → target block for every UAV (the search reuses prefix sums across
    // routes then), each UAV with its own entry and exit.
    for seed in 0..6u64 {
        let base = planar_instance(seed, 3, 9, 0.5);
        let n = base.n_targets();
        let uavs: Vec<UavCosts> = (0..3)
            .map(|u| UavCosts {
                entry_to_target: (0..n).map(|j| Some(base.cost(u, n, j))).collect(),
                target_to_exit: (0..n).map(|j| Some(base.cost(u, j, n))).collect(),
                entry_to_exit: Some(base.cost(u, n, n)),
                target_to_target: (0..n)
                    .map(|a| (0..n).map(|b| Some(base.cost(0, a, b))).collect())
                    .collect(),
            })
            .collect();
        for &lambda in &[0.0, 0.5, 1.0] {
            let p = Problem::new(lambda, n, &uavs).unwrap();
            let ex = solve_exact(&p, &ExactOptions::default()).unwrap();
            let h = solve_heuristic(&p, &iters(300, seed));
            let f = independent_objective(&p, &h.assignment.routes);
            assert!(
                close(f, ex.objective),
                "seed {seed} λ {lambda}: {f} vs {}",
                ex.objective
            );
        }
    }
}
