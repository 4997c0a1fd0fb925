//! Hard legs that once failed: a 500-m turn-back (two targets 500 m apart with opposite
//! courses) stopped at the iteration limit at t_f 45.9 s; from the CBC guess it must
//! converge, flyable, within 0.5 % of CasADi + IPOPT's optimum on an RK4 multiple-shooting
//! transcription (85.56 s with N = 100, 85.52 s with N = 200; the figures the issue on hard
//! legs recorded).

use uavmp_gpm::LegOptions;
use uavmp_model::{Aircraft, State};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

fn state(x: f64, y: f64, course: f64) -> uavmp_model::StateRad {
    State {
        x_m: x,
        y_m: y,
        h_m: 4000.0,
        speed_mps: 250.0,
        course_deg: course,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    }
    .to_rad()
}

#[test]
fn a_500_m_turn_back_converges_to_the_peer_optimum() {
    let ac = Aircraft::default();
    let run = solve_leg_from(
        GuessKind::Ci,
        &state(20_000.0, 20_000.0, 0.0),
        &state(20_500.0, 20_000.0, 180.0),
        &[],
        &ac,
        None,
        &LegOptions::default(),
    )
    .unwrap();
    let out = run.output();
    assert_eq!(out.status, "converged", "{:?}", out.reason);
    let ipopt = 85.52;
    assert!(
        ((out.t_f_s - ipopt) / ipopt).abs() < 0.005,
        "t_f {} vs IPOPT's {ipopt}",
        out.t_f_s
    );
}
