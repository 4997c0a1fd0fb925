//! A leg that turns more than 135° (OONO:2 of the random study, seed 1) is solved both ways
//! round on the coarse mesh and only the way with the shorter coarse t_f on the real mesh
//! (decision 0028): the same t_f as solving both ways in full and keeping the better, for
//! fewer iterations.

use uavmp_gpm::aircraft_leg::end_course_candidates;
use uavmp_gpm::{LegOptions, solve_leg, solve_leg_si, straight_line_guess};
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};

#[test]
fn only_the_better_way_round_is_solved_in_full() {
    let ac = Aircraft::default();
    let leg = random_legs(LegClass::Oono, 3, 1, &ac).pop().expect("leg 2");
    let opts = LegOptions::default();
    let (short, other) = end_course_candidates(&leg.from, &leg.to);
    assert!(
        (short - leg.from.course).abs() > 135f64.to_radians(),
        "the leg turns {:.0}°, not enough to try both ways",
        (short - leg.from.course).abs().to_degrees()
    );
    let full: Vec<_> = [short, other]
        .iter()
        .map(|&c| {
            let g = straight_line_guess(&leg.from, &leg.to, c);
            solve_leg(&ac, &leg.from, &leg.to, &leg.obstacles, &g, &opts)
        })
        .collect();
    let best = full
        .iter()
        .filter(|s| s.gpm.status.is_converged())
        .map(|s| s.gpm.t_f)
        .fold(f64::INFINITY, f64::min);
    assert!(best.is_finite(), "neither way round converged");
    let screened = solve_leg_si(&ac, &leg.from, &leg.to, &leg.obstacles, &opts);
    assert!(
        screened.gpm.status.is_converged(),
        "{:?}",
        screened.gpm.status
    );
    assert!(
        (screened.gpm.t_f - best).abs() <= 5e-4 * best,
        "t_f {} against the better full solve's {best}",
        screened.gpm.t_f
    );
    let both: usize = full.iter().map(|s| s.gpm.stats.ipm_iterations).sum();
    assert!(
        screened.gpm.stats.ipm_iterations < both,
        "{} iterations against {both} for both ways in full",
        screened.gpm.stats.ipm_iterations
    );
}
