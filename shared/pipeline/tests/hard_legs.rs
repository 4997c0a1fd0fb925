//! Hard legs from the CBC guess (the loops the straight line lacks), converged and flyable
//! within 0.5 % of CasADi + IPOPT's optimum on an RK4 multiple-shooting transcription with
//! N = 100, as `cargo bench -p uavmp-experiments --bench peer -- --legs hard` measured it
//! (2026-12-17): a 500-m turn-back (which once stopped at the iteration limit at t_f 45.9 s),
//! IPOPT 85.5625 s; a 4000-m climb with a turn-back within 1.5 km, IPOPT 128.998 s.

use uavmp_gpm::{LegOptions, hard_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::legs::solve_leg_from;

#[test]
fn hard_legs_converge_to_the_peer_optimum() {
    for (name, ipopt) in [
        ("turn-back 500 m", 85.5625),
        ("climb 4000 m, turn-back", 128.998),
    ] {
        let leg = hard_legs()
            .into_iter()
            .find(|l| l.name == name)
            .expect("a hard leg of that name");
        let run = solve_leg_from(
            GuessKind::Ci,
            &leg.start,
            &leg.end,
            &leg.obstacles,
            &leg.aircraft,
            None,
            &LegOptions::default(),
        )
        .unwrap();
        let out = run.output();
        assert_eq!(out.status, "converged", "{name}: {:?}", out.reason);
        assert!(
            ((out.t_f_s - ipopt) / ipopt).abs() < 0.005,
            "{name}: t_f {} vs IPOPT's {ipopt}",
            out.t_f_s
        );
    }
}
