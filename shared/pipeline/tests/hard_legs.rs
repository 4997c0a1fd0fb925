//! Hard legs from the CBC guess (the loops the straight line lacks), converged and flyable
//! within 0.5 % of CasADi + IPOPT's optimum on an RK4 multiple-shooting transcription with
//! N = 100, as `cargo bench -p uavmp-experiments --bench peer -- --legs hard` measured it
//! (2026-12-17): a 500-m turn-back (which once stopped at the iteration limit at t_f 45.9 s),
//! IPOPT 85.5625 s; a 4000-m climb with a turn-back within 1.5 km, IPOPT 128.998 s. And seeded
//! legs of `uavmp experiment hard` on which the solver failed before their guesses were
//! planned again with wider turns or a loop, with IPOPT's optima from `-- --legs hard
//! --guess ci --hard-per-kind 10` (2026-12-17, 08:18 UTC, IPOPT started from the guess ours
//! converged from).

use uavmp_gpm::{LegOptions, hand_made_hard_legs};
use uavmp_model::Aircraft;
use uavmp_paths::guess::GuessKind;
use uavmp_paths::hard::{HardKind, hard_legs};
use uavmp_pipeline::legs::solve_leg_from;

#[test]
fn hard_legs_converge_to_the_peer_optimum() {
    for (name, ipopt) in [
        ("turn-back 500 m", 85.5625),
        ("climb 4000 m, turn-back", 128.998),
    ] {
        let leg = hand_made_hard_legs()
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

#[test]
fn seeded_hard_legs_that_failed_converge_to_the_peer_optimum() {
    let ac = Aircraft::default();
    // (kind, index, IPOPT's t_f, what the leg did before): SHORT:9 stopped at the iteration
    // limit at 44.3 s, CLIMB:1 was "infeasible" at 69.6 s, DOME:8 stopped at the iteration
    // limit at 37.0 s (all from stage 1's 3-km turns), LOOP:4 (a change of speed alone) was
    // "infeasible" at 1.0 s from a guess of no length.
    for (kind, k, ipopt) in [
        (HardKind::Short, 9, 72.334915),
        (HardKind::Climb, 1, 208.998129),
        (HardKind::NearDome, 8, 102.685128),
        (HardKind::Loop, 4, 140.709923),
    ] {
        let leg = hard_legs(kind, k + 1, 1, &ac).pop().expect("a seeded leg");
        let run = solve_leg_from(
            GuessKind::Ci,
            &leg.from,
            &leg.to,
            &leg.obstacles,
            &ac,
            leg.cbc.as_ref(),
            &LegOptions::default(),
        )
        .unwrap();
        let out = run.output();
        let name = format!("{}:{k}", kind.name());
        assert_eq!(out.status, "converged", "{name}: {:?}", out.reason);
        assert!(
            ((out.t_f_s - ipopt) / ipopt).abs() < 0.005,
            "{name}: t_f {} vs IPOPT's {ipopt}",
            out.t_f_s
        );
        // SHORT:9 and DOME:8 need the re-planned guess, the loop does not. CLIMB:1 is on the
        // edge: from stage 1's turns it converged with 8 LG points per interval since the
        // adaptive barrier (decision 0023), with 5 (decision 0027) it needed the wider turns,
        // and since a failed line search is retried with a larger shift it converges from
        // stage 1's turns again.
        assert_eq!(
            out.guess_turn_radius_m.is_some(),
            matches!(kind, HardKind::Short | HardKind::NearDome),
            "{name}: {:?}",
            out.guess_turn_radius_m
        );
    }
}
