//! The article's mission through the zenoh front door with two workers gives the same
//! assignment and the same t_f per leg (1e-9 relative) as `uavmp plan` with the same seed.
//! The one test that flies the whole 8-leg mission (about a minute of CPU each way).

use std::time::Duration;
use uavmp_system_tests::*;

#[test]
fn the_article_mission_through_zenoh_matches_uavmp_plan() {
    let mission = repo_root().join("missions/paper-3uav-5tgt.json");
    let mut st = Stack::new("article");
    st.start_coordinator();
    st.start_worker("a");
    st.start_worker("b");
    let s = st.client();
    let id = submit(&s, &std::fs::read(&mission).unwrap())["mission_id"]
        .as_str()
        .expect("accepted")
        .to_string();
    let stt = wait_done(&s, &id, Duration::from_secs(1800));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    let remote = result(&s, &id);
    drop(st);
    let local = plan_in_process(&mission, &scratch("article-local"));
    assert_same_plan(&local, &remote);
    assert_eq!(remote["article_assignment"], local["article_assignment"]);
    assert_eq!(leg_keys(&remote).len(), 8);
}
