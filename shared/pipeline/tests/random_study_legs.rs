//! Legs of the random study (seed 1) on which the solver once failed, solved from CI: the
//! first QP at the guess is primal infeasible and the elastic re-solve failed numerically
//! at the default regularisation (status `infeasible` after 2 QPs). They must converge and
//! land where the guesses that did converge put them (t_f of BI / CR / SI in that run of
//! the study, at c81f454, within 0.5 s). The SQP's elastic mode is what they test, so they
//! are solved by the SQP alone (the interior point, the default, has no elastic QPs).

use uavmp_gpm::LegOptions;
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

fn solve(class: LegClass, k: usize) -> (String, f64, f64) {
    let ac = Aircraft::default();
    let leg = random_legs(class, k + 1, 1, &ac)
        .pop()
        .expect("leg k of the class");
    // The CBC path planned afresh (None), as the study does.
    let run = solve_leg_from(
        GuessKind::Ci,
        &leg.from,
        &leg.to,
        &leg.obstacles,
        &ac,
        None,
        &LegOptions {
            interior_point: None,
            ..LegOptions::default()
        },
    )
    .unwrap();
    let out = run.output();
    (
        out.status.to_string(),
        out.t_f_s,
        out.verification.final_position_error_m,
    )
}

#[test]
fn a_failed_elastic_qp_is_retried_and_the_leg_converges() {
    // (class, leg within the class, best t_f another guess found in the study)
    for (class, k, best) in [
        (LegClass::Bawo, 75, 100.099334273),
        (LegClass::Towo, 12, 125.354276407),
    ] {
        let (status, t_f, err) = solve(class, k);
        assert_eq!(status, "converged", "{}:{k}", class.name());
        assert!(
            (t_f - best).abs() < 0.5,
            "{}:{k}: t_f {t_f} vs {best}",
            class.name()
        );
        assert!(err < 12.0, "{}:{k}: end error {err} m", class.name());
    }
}
