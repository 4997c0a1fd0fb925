//! The aircraft leg: generic dynamics against the model crate's f64 derivative, exact
//! derivatives against finite differences, and two of the article's legs solved from SI
//! and verified by integration (the other six run in `benches/legs.rs`), the mesh
//! refinement of a leg whose verified end point misses, and a leg without a trajectory.

use proptest::prelude::*;
use uavmp_gpm::aircraft_leg::{AircraftLeg, aircraft_dynamics, end_course_candidates};
use uavmp_gpm::transcription::{Mesh, Transcription};
use uavmp_gpm::{LegOptions, SolveStatus, article_legs, solve_leg_si, straight_line_guess};
use uavmp_model::{Aircraft, Obstacle};

#[allow(clippy::needless_range_loop)]
mod derivatives_common {
    include!("common/derivatives_check.rs");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(20261217), ..ProptestConfig::default() })]
    #[test]
    fn dynamics_match_the_model(
        x in -5e4f64..5e4, y in -5e4f64..5e4, h in 2000f64..10000.0, v in 180f64..300.0,
        g in -1.0f64..1.0, psi in -7.0f64..7.0, a in -0.1f64..0.2, mu in -1.0f64..1.0,
        ad in -0.1f64..0.1, md in -0.15f64..0.15, d in 0.0f64..1.0,
    ) {
        let ac = Aircraft::default();
        let s = [x, y, h, v, g, psi, a, mu];
        let u = [ad, md, d];
        let want = ac.state_derivative(&s, &u);
        let mut got = [0.0; 8];
        aircraft_dynamics(&ac, &s, &u, &mut got);
        for i in 0..8 {
            prop_assert!((got[i] - want[i]).abs() <= 1e-12 * (1.0 + want[i].abs()), "{i}: {} vs {}", got[i], want[i]);
        }
    }
}

fn obstacle_leg() -> AircraftLeg {
    // UAV2 entry2 → T1 flies straight at the dome at (27 km, 12 km).
    let l = &article_legs()[3];
    let (short, _) = end_course_candidates(&l.start, &l.end);
    let mut end = l.end;
    end.course = short;
    AircraftLeg {
        aircraft: l.aircraft,
        start: l.start,
        end,
        obstacles: l.obstacles.clone(),
        margin_m: 50.0,
    }
}

#[test]
fn aircraft_jacobian_and_hessian_match_finite_differences() {
    let leg = obstacle_leg();
    let g = straight_line_guess(&leg.start, &leg.end, leg.end.course);
    let tr = Transcription::new(&leg, &Mesh::uniform(3, 5));
    let guess = uavmp_gpm::Guess {
        t: g.t_s.clone(),
        x: g.states.iter().map(|s| s.to_vec()).collect(),
        u: Some(vec![vec![0.01, -0.02, 0.6]; g.t_s.len()]),
    };
    let mut z = tr.initial_point(&guess, g.duration_s());
    // Move off the symmetric guess so that every derivative is exercised.
    for (i, v) in z.iter_mut().enumerate() {
        *v += 0.01 * ((i as f64) * 0.7).sin();
    }
    derivatives_common::check_jacobian(&tr, &z).unwrap();
    derivatives_common::check_node_hessian(&tr, &z).unwrap();
}

#[test]
fn article_legs_converge_from_si() {
    let legs = article_legs();
    assert_eq!(legs.len(), 8);
    let opts = LegOptions::default();
    for idx in [0usize, 3] {
        let l = &legs[idx];
        let s = solve_leg_si(&l.aircraft, &l.start, &l.end, &l.obstacles, &opts);
        let v = &s.verification;
        assert!(
            s.is_converged(),
            "{}: {:?} {:?}",
            l.name,
            s.status(),
            s.gpm.stats
        );
        assert!(
            v.end_position_error_m < 12.0,
            "{}: end error {} m",
            l.name,
            v.end_position_error_m
        );
        assert!(
            v.end_speed_error_mps < 1.0,
            "{}: speed error {}",
            l.name,
            v.end_speed_error_mps
        );
        // Clearance holds as flown (50 m margin at the nodes).
        assert!(
            v.min_obstacle_clearance_m >= 0.0,
            "{}: clearance {}",
            l.name,
            v.min_obstacle_clearance_m
        );
        // Resampling: ≤ 1 s apart, both ends, the fixed end state reached.
        let r = s.gpm.resample(1.0);
        assert_eq!(r.t[0], 0.0);
        assert_eq!(*r.t.last().unwrap(), s.gpm.t_f);
        assert!(r.t.windows(2).all(|w| w[1] - w[0] <= 1.0 + 1e-12));
        let e = r.x.last().unwrap();
        assert!((e[0] - l.end.x).abs() < 1e-3 && (e[1] - l.end.y).abs() < 1e-3);
        assert!(s.gpm.t_f > 60.0 && s.gpm.t_f < 400.0);
    }
}

#[test]
fn a_leg_whose_end_point_misses_is_solved_again_on_a_finer_mesh() {
    // A mesh of 30 s intervals is too coarse for this leg: the flown end point misses by
    // more than 8 m. With refinement on, the leg is solved again on a finer mesh.
    let l = &article_legs()[0];
    let coarse = LegOptions {
        max_interval_s: 30.0,
        refine_above_m: None,
        ..LegOptions::default()
    };
    let plain = solve_leg_si(&l.aircraft, &l.start, &l.end, &l.obstacles, &coarse);
    assert!(plain.gpm.status.is_converged());
    let miss = plain.verification.end_position_error_m;
    assert!(miss > 8.0, "the coarse mesh should miss: {miss} m");
    assert_eq!(plain.gpm.stats.refine_qps, 0);
    let refined = solve_leg_si(
        &l.aircraft,
        &l.start,
        &l.end,
        &l.obstacles,
        &LegOptions {
            refine_above_m: Some(8.0),
            ..coarse
        },
    );
    assert!(refined.gpm.status.is_converged());
    let st = &refined.gpm.stats;
    assert!(st.refine_qps > 0);
    // The first solve is the plain one, counted once, plus the re-solve.
    assert_eq!(st.qps, plain.gpm.stats.qps + st.refine_qps, "{st:?}");
    // The re-solve was kept: it is on the finer mesh.
    assert!(refined.gpm.intervals.len() > plain.gpm.intervals.len());
    assert!(
        refined.verification.end_position_error_m < miss,
        "{} m after, {miss} m before",
        refined.verification.end_position_error_m
    );
    // Same optimum within the discretisation's spread (docs/prototype-notes.md: ~0.05 s).
    assert!((refined.gpm.t_f - plain.gpm.t_f).abs() < 0.5);
}

#[test]
fn a_leg_that_fails_on_its_coarse_mesh_gets_no_sqp_on_its_real_mesh() {
    // UAV1 entry1 → T5 with a dome over its end point: no trajectory reaches the end.
    let l = &article_legs()[0];
    let dome = Obstacle {
        x_m: l.end.x,
        y_m: l.end.y,
        z_m: 0.0,
        radius_m: l.end.h + 2000.0,
    };
    let s = solve_leg_si(
        &l.aircraft,
        &l.start,
        &l.end,
        &[dome],
        &LegOptions::default(),
    );
    let st = &s.gpm.stats;
    // The coarse mesh failed, its SQP included (elastic QPs are the SQP's alone)…
    assert!(st.coarse_qps > 0 && st.elastic_qps > 0, "{st:?}");
    // …and the real mesh's failure is the interior point's own: an SQP after it would have
    // put its own status (that it gave up, a QP that failed, the violation irreducible, its
    // iteration limit) in its place.
    match &s.gpm.status {
        SolveStatus::SolverFailed { reason } => {
            assert!(
                !reason.contains("SQP") && !reason.contains("QP "),
                "{reason}"
            )
        }
        // The interior point's own limit: exactly its iterations on the real mesh.
        SolveStatus::IterationLimit => assert_eq!(
            st.qps - st.coarse_qps,
            uavmp_gpm::ipm::IpmSettings::default().max_iterations,
            "{st:?}"
        ),
        other => panic!("{other:?}"),
    }
}
