//! Hard legs from the CBC guess (the loops the straight line lacks), converged and flyable
//! within 0.5 % of CasADi + IPOPT's optimum on an RK4 multiple-shooting transcription with
//! N = 100, as `cargo bench -p uavmp-experiments --bench peer -- --legs hard` measured it
//! (2026-12-17): a 500-m turn-back (which once stopped at the iteration limit at t_f 45.9 s),
//! IPOPT 85.5625 s; a 4000-m climb with a turn-back within 1.5 km, IPOPT 128.998 s.

use uavmp_gpm::LegOptions;
use uavmp_model::{Aircraft, State};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

fn state(x: f64, y: f64, h: f64, course: f64) -> uavmp_model::StateRad {
    State {
        x_m: x,
        y_m: y,
        h_m: h,
        speed_mps: 250.0,
        course_deg: course,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    }
    .to_rad()
}

fn solve(from: uavmp_model::StateRad, to: uavmp_model::StateRad) -> (String, f64) {
    let run = solve_leg_from(
        GuessKind::Ci,
        &from,
        &to,
        &[],
        &Aircraft::default(),
        None,
        &LegOptions::default(),
    )
    .unwrap();
    let out = run.output();
    assert_eq!(out.status, "converged", "{:?}", out.reason);
    (out.status.to_string(), out.t_f_s)
}

#[test]
fn hard_legs_converge_to_the_peer_optimum() {
    for (name, from, to, ipopt) in [
        (
            "turn-back 500 m",
            state(20_000.0, 20_000.0, 4000.0, 0.0),
            state(20_500.0, 20_000.0, 4000.0, 180.0),
            85.5625,
        ),
        (
            "climb 4000 m, turn-back",
            state(0.0, 0.0, 2000.0, 0.0),
            state(0.0, 1500.0, 6000.0, 180.0),
            128.998,
        ),
    ] {
        let (_, t_f) = solve(from, to);
        assert!(
            ((t_f - ipopt) / ipopt).abs() < 0.005,
            "{name}: t_f {t_f} vs IPOPT's {ipopt}"
        );
    }
}
