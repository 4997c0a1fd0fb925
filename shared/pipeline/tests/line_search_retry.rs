//! A leg of the random study (BANO:18, seed 1, from CI) whose main mesh the interior point
//! once gave up on near its solution: the line search found no acceptable point along a
//! step that had left the region where the constraints' linearisation holds, and the
//! fallbacks (fixed duration, then the SQP) took 179 iterations and 4 s. Solved again with a
//! larger shift of the Hessian (decision 0023, "line search"), it converges by the interior
//! point alone, to the SQP's optimum within 0.05 %.

use uavmp_gpm::LegOptions;
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

#[test]
fn a_failed_line_search_is_retried_with_a_larger_shift_instead_of_falling_back() {
    let ac = Aircraft::default();
    let leg = random_legs(LegClass::Bano, 19, 1, &ac)
        .pop()
        .expect("leg 18");
    let run = solve_leg_from(
        GuessKind::Ci,
        &leg.from,
        &leg.to,
        &leg.obstacles,
        &ac,
        None,
        &LegOptions::default(),
    )
    .unwrap();
    let stats = &run.solution.gpm.stats;
    let out = run.output();
    assert_eq!(out.status, "converged", "{:?}", out.reason);
    assert_eq!(stats.fallbacks, 0, "{stats:?}");
    assert!(stats.line_search_retries >= 1, "{stats:?}");
    // The SQP's t_f for this leg before the retry existed (152.622604 s at 0d67cea).
    let sqp = 152.622604;
    assert!(
        (out.t_f_s - sqp).abs() <= 5e-4 * sqp,
        "t_f {} vs {sqp}",
        out.t_f_s
    );
    assert!(out.verification.final_position_error_m < 12.0);
}
