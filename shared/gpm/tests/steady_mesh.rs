//! A long cruise between two manoeuvres: the real mesh's intervals are merged where the
//! coarse solution flies steadily (`LegOptions::merge_steady`), and the leg comes out as it
//! does on the uniform mesh — converged, flyable, the same t_f within 0.05 %.

use uavmp_gpm::{LegOptions, solve_leg_si};
use uavmp_model::{Aircraft, State};

#[test]
fn a_long_cruise_is_solved_on_fewer_intervals_with_the_same_result() {
    let s = |x: f64, y: f64, course_deg: f64| {
        State {
            x_m: x,
            y_m: y,
            h_m: 4000.0,
            speed_mps: 250.0,
            course_deg,
            pitch_deg: 0.0,
            roll_deg: 0.0,
        }
        .to_rad()
    };
    // 90 km north, arriving heading east: a cruise of about 5 minutes, a turn at its end.
    let (start, end) = (s(0.0, 0.0, 0.0), s(5_000.0, 90_000.0, 90.0));
    let ac = Aircraft::default();
    let merged = solve_leg_si(&ac, &start, &end, &[], &LegOptions::default());
    let uniform_opts = LegOptions {
        merge_steady: false,
        ..LegOptions::default()
    };
    let uniform = solve_leg_si(&ac, &start, &end, &[], &uniform_opts);
    for (what, sol) in [("merged", &merged), ("uniform", &uniform)] {
        // `converged` only when the flown trajectory passes every check (flyable).
        assert!(sol.is_converged(), "{what}: {:?}", sol.status());
        assert!(
            sol.verification.flyable(),
            "{what}: {:?}",
            sol.verification.failures
        );
    }
    let (km, ku) = (merged.gpm.intervals.len(), uniform.gpm.intervals.len());
    assert!(
        (km as f64) < 0.85 * ku as f64,
        "merged mesh {km} intervals against {ku}"
    );
    let rel = (merged.gpm.t_f - uniform.gpm.t_f).abs() / uniform.gpm.t_f;
    assert!(
        rel <= 5e-4,
        "t_f {} against {} on the uniform mesh",
        merged.gpm.t_f,
        uniform.gpm.t_f
    );
}
