//! A leg of the random study (BANO:7, seed 1, from CI) whose main mesh the interior point
//! gives up on near its solution without the retry: the line search finds no acceptable
//! point (violation 1.4·10⁻⁵, μ 10⁻⁸) along a step that has left the region where the
//! constraints' linearisation holds, and the fallbacks (fixed duration, then the SQP) take
//! 127 iterations and 0.8 s. Solved again with a larger shift of the Hessian (decision 0023,
//! "line search"), it converges by the interior point alone (79 iterations, 0.25 s), to the
//! SQP's optimum within 0.05 %. (The leg was BANO:18 until the supernodal factorisation
//! and the closed-form Hessian of decision 0028 changed the iterates' rounding; BANO:18 no
//! longer needs the retry.)

use uavmp_gpm::LegOptions;
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

#[test]
fn a_failed_line_search_is_retried_with_a_larger_shift_instead_of_falling_back() {
    let ac = Aircraft::default();
    let leg = random_legs(LegClass::Bano, 8, 1, &ac).pop().expect("leg 7");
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
    // The SQP's t_f for this leg (`leg_trace BANO:7 ci --sqp`: 140.854 s).
    let sqp = 140.854;
    assert!(
        (out.t_f_s - sqp).abs() <= 5e-4 * sqp,
        "t_f {} vs {sqp}",
        out.t_f_s
    );
    assert!(out.verification.final_position_error_m < 12.0);
}
