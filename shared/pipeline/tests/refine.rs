//! The closed-loop assignment (uavmp_pipeline::refine) on a mission whose answer is known:
//! stage 1 gives the target to UAV 1, which enters at V_min and would have to reach V_max at
//! the target 8 km on — a speed change its straight CBC path cannot hold and GPM cannot fly
//! from it. The closed loop must learn that and give the target to UAV 2.

use uavmp_pipeline::{PlanOptions, plan_mission_refined};

#[test]
fn the_closed_loop_moves_the_target_to_the_uav_that_can_fly_it() {
    let text = include_str!("../../../missions/refine-switch-2uav-1tgt.json");
    let m = uavmp_model::parse_mission("refine-switch", text).unwrap();
    let r = plan_mission_refined(&m, &PlanOptions::default(), 5, &|_, _| {}).unwrap();
    let f = r.refinement.as_ref().unwrap();
    // Round 1: stage 1's assignment, target on UAV 1, a leg not flown.
    assert_eq!(f.rounds[0].routes, vec![(1, vec![1]), (2, vec![])]);
    assert_eq!(f.rounds[0].objective_flown_s, None);
    assert_eq!(f.rounds[0].legs_solved, 3);
    // Round 2 moves it; round 3 repeats round 2 with nothing left to fly.
    assert_eq!(f.rounds[1].routes, vec![(1, vec![]), (2, vec![1])]);
    assert_eq!(f.rounds.len(), 3, "{f:?}");
    assert_eq!(f.rounds[2].routes, f.rounds[1].routes);
    assert_eq!(f.rounds[2].legs_solved, 0);
    assert_eq!(f.stop, "repeated");
    assert_eq!(f.chosen_round, 1);
    assert!(r.all_legs_converged);
    // The plan's C_i are the sums of its legs' flown t_f, and its F is round 2's.
    for route in &r.assignment.routes {
        let flown: f64 = r
            .legs
            .iter()
            .filter(|l| l.uav as i64 == route.uav)
            .map(|l| l.trajectory.t_f_s)
            .sum();
        assert!(
            (route.cost - flown).abs() < 1e-9,
            "UAV {}: {} vs {flown}",
            route.uav,
            route.cost
        );
    }
    let f2 = f.rounds[1].objective_flown_s.unwrap();
    assert!((r.assignment.objective - f2).abs() < 1e-9);
}
