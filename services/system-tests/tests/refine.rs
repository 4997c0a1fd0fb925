//! The closed loop in the stack: `uavmp submit --refine` on the mission whose answer is known
//! (missions/refine-switch-2uav-1tgt.json: stage 1 gives the target to UAV 1, whose leg to it
//! GPM cannot fly, so the loop must move it to UAV 2) gives the plan and the record of rounds
//! that `uavmp plan --refine` gives in one process — also when the coordinator is killed
//! between rounds and restarted.

use std::time::Duration;
use uavmp_system_tests::*;

fn refine_mission() -> std::path::PathBuf {
    repo_root().join("missions/refine-switch-2uav-1tgt.json")
}

/// The rounds of two `refinement` records agree: routes, legs flown, stop, chosen round, and
/// F under flown times to 1e-9 relative.
fn assert_same_refinement(a: &serde_json::Value, b: &serde_json::Value) {
    let (ra, rb) = (&a["refinement"], &b["refinement"]);
    assert_eq!(ra["stop"], rb["stop"], "{ra}\n{rb}");
    assert_eq!(ra["chosen_round"], rb["chosen_round"], "{ra}\n{rb}");
    let (xa, xb) = (
        ra["rounds"].as_array().unwrap(),
        rb["rounds"].as_array().unwrap(),
    );
    assert_eq!(xa.len(), xb.len(), "{ra}\n{rb}");
    for (x, y) in xa.iter().zip(xb) {
        assert_eq!(x["routes"], y["routes"]);
        assert_eq!(x["legs_solved"], y["legs_solved"]);
        match (
            x["objective_flown_s"].as_f64(),
            y["objective_flown_s"].as_f64(),
        ) {
            (Some(p), Some(q)) => assert!((p - q).abs() <= 1e-9 * p.abs(), "{p} vs {q}"),
            (p, q) => assert_eq!(p, q),
        }
    }
}

#[test]
fn submit_refine_moves_the_target_like_plan_refine_and_survives_a_restart() {
    let local = plan_in_process_with(&refine_mission(), &scratch("refine-local"), &["--refine"]);
    // What the in-process loop does on this mission (shared/pipeline/tests/refine.rs).
    assert_eq!(local["refinement"]["stop"], "repeated");
    assert_eq!(local["refinement"]["chosen_round"], 1);

    let mut st = Stack::new("refine");
    st.start_coordinator();
    st.start_worker("a");
    st.start_worker("b");
    let (_, remote) = st.submit_and_wait(&refine_mission(), &st.dir.join("remote"), &["--refine"]);
    assert_same_refinement(&local, &remote);
    assert_same_plan(&local, &remote);
    assert_eq!(remote["all_legs_converged"], true);
    // The target moved to UAV 2: UAV 1 flies entry → exit, UAV 2 entry → target → exit.
    assert_eq!(leg_keys(&remote), vec![(1, 0), (2, 0), (2, 1)]);
    let clog = st.coordinator.as_ref().unwrap().log_text();
    assert!(!clog.contains("panicked"), "{clog}");

    // Again, the coordinator killed once the first round is closed and started again: it
    // resumes the loop from its store and ends with the same plan.
    let s = st.client();
    let mut text: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(refine_mission()).unwrap()).unwrap();
    text["refine_rounds"] = 5.into();
    text["name"] = "refine-restart".into();
    let id = submit(&s, text.to_string().as_bytes())["mission_id"]
        .as_str()
        .expect("accepted")
        .to_string();
    let c = st.coordinator.as_mut().unwrap();
    assert!(
        c.wait_for(&format!("mission {id} round 1:"), Duration::from_secs(300)),
        "{}",
        st.logs()
    );
    st.coordinator.as_mut().unwrap().kill();
    st.start_coordinator();
    let s = st.client();
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    let again = result(&s, &id);
    assert_same_refinement(&local, &again);
    assert_eq!(leg_keys(&again), vec![(1, 0), (2, 0), (2, 1)]);
}
