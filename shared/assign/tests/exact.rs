//! The exact solver against the brute-force oracle on many small random instances, and the
//! edge cases: one UAV, more UAVs than targets, no targets, forbidden edges, min-sum vs
//! min-max optima that differ, clean refusal beyond the limits.

mod common;
use common::*;
use uavmp_assign::*;

#[test]
fn exact_equals_brute_force_on_random_instances() {
    let mut checked = 0;
    for seed in 0..60u64 {
        let m = 1 + (seed % 3) as usize;
        let n = (seed % 7) as usize;
        for &lambda in &[0.0, 0.5, 1.0] {
            let forbid = if seed % 4 == 0 { 0.3 } else { 0.0 };
            let p = random_instance(seed, m, n, lambda, forbid);
            let bf = brute_force(&p);
            match solve_exact(&p, &ExactOptions::default()) {
                Ok(s) => {
                    let bf = bf.expect("exact found a solution, brute force must too");
                    let f = independent_objective(&p, &s.assignment.routes);
                    assert!(
                        close(f, bf),
                        "seed {seed} λ {lambda}: exact {f} vs brute {bf}"
                    );
                    assert!(close(s.objective, f));
                    let ev = p.evaluate(&s.assignment).unwrap();
                    assert!(close(ev.objective, f));
                    checked += 1;
                }
                Err(ExactError::Infeasible) => assert!(bf.is_none(), "seed {seed}"),
                Err(e) => panic!("seed {seed}: {e}"),
            }
        }
    }
    assert!(checked > 150);
}

#[test]
fn more_uavs_than_targets_and_one_uav() {
    for seed in 100..110u64 {
        for &(m, n) in &[(5usize, 2usize), (4, 3), (1, 7)] {
            for &lambda in &[0.0, 0.5, 1.0] {
                let p = random_instance(seed, m, n, lambda, 0.0);
                let s = solve_exact(&p, &ExactOptions::default()).unwrap();
                let bf = brute_force(&p).unwrap();
                assert!(close(independent_objective(&p, &s.assignment.routes), bf));
            }
        }
    }
}

#[test]
fn no_targets() {
    let p = random_instance(7, 3, 0, 0.5, 0.0);
    let s = solve_exact(&p, &ExactOptions::default()).unwrap();
    assert!(s.assignment.routes.iter().all(|r| r.is_empty()));
    let e2e: Vec<f64> = (0..3).map(|u| p.cost(u, 0, 0)).collect();
    let want = 0.5 * e2e.iter().sum::<f64>() + 0.5 * e2e.iter().copied().fold(0.0, f64::max);
    assert!(close(s.objective, want));
}

/// Two identical UAVs at the origin, targets at (10, 0) and (0, 10), Euclidean costs.
/// Min-sum: one UAV takes both (10 + √200 + 10 ≈ 34.14), the other stays (0).
/// Min-max: one target each, 20 and 20 (Σ 40, max 20).
pub fn sum_vs_max_instance(lambda: f64) -> Problem {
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
    Problem::new(lambda, 2, &[u.clone(), u]).unwrap()
}

#[test]
fn min_sum_and_min_max_optima_differ() {
    let one_route = 20.0 + 200f64.sqrt();
    let s = solve_exact(&sum_vs_max_instance(1.0), &ExactOptions::default()).unwrap();
    assert!(close(s.objective, one_route));
    assert_eq!(
        s.assignment.routes.iter().filter(|r| r.is_empty()).count(),
        1
    );

    let p = sum_vs_max_instance(0.0);
    let s = solve_exact(&p, &ExactOptions::default()).unwrap();
    assert!(close(s.objective, 20.0));
    assert!(s.assignment.routes.iter().all(|r| r.len() == 1));
    let ev = p.evaluate(&s.assignment).unwrap();
    assert!(close(ev.sum, 40.0) && close(ev.max, 20.0));

    // λ = 0.5: one route 0.5·34.14 + 0.5·34.14 = 34.14 vs split 0.5·40 + 0.5·20 = 30.
    let s = solve_exact(&sum_vs_max_instance(0.5), &ExactOptions::default()).unwrap();
    assert!(close(s.objective, 30.0));
    // λ = 0.9: 34.14 vs 0.9·40 + 0.1·20 = 38: one route wins.
    let s = solve_exact(&sum_vs_max_instance(0.9), &ExactOptions::default()).unwrap();
    assert!(close(s.objective, one_route));
}

#[test]
fn forbidden_edges_are_respected() {
    for seed in 200..230u64 {
        let p = random_instance(seed, 2, 5, 0.5, 0.5);
        match solve_exact(&p, &ExactOptions::default()) {
            Ok(s) => {
                assert!(p.evaluate(&s.assignment).is_ok());
                assert!(close(s.objective, brute_force(&p).unwrap()));
            }
            Err(ExactError::Infeasible) => assert_eq!(brute_force(&p), None),
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn refuses_cleanly() {
    let p = random_instance(1, 2, 18, 0.5, 0.0);
    assert!(matches!(
        solve_exact(&p, &ExactOptions::default()),
        Err(ExactError::TooLarge { n: 18, .. })
    ));
    let p = random_instance(1, 6, 15, 0.5, 0.0);
    let opts = ExactOptions {
        time_limit_s: 0.01,
        ..Default::default()
    };
    assert!(matches!(
        solve_exact(&p, &opts),
        Err(ExactError::TimeLimit(_))
    ));
}
