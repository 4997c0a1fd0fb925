//! Workers on "other hosts" that reach the coordinator only through a zenoh router started
//! from the stack's own `orchestration/zenoh/router.json5` (docs/deploy.md): a worker
//! connected to the router alone takes legs and the mission completes.

use std::process::Command;
use std::time::Duration;
use uavmp_system_tests::*;

#[test]
fn a_worker_behind_a_zenoh_router_takes_legs() {
    let mut st = Stack::new("router");
    let router_port = free_port();
    let router_ep = format!("tcp/127.0.0.1:{router_port}");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_zenoh-router"));
    cmd.arg("--config")
        .arg(repo_root().join("orchestration/zenoh/router.json5"))
        .args(["--listen", &router_ep]);
    let mut router = Proc::spawn(&mut cmd, st.dir.join("router.log"));
    assert!(
        router.wait_for("router ready", Duration::from_secs(30)),
        "{}",
        router.log_text()
    );
    // The coordinator keeps its loopback front door and also joins the router.
    st.coordinator_args = vec!["--connect".into(), router_ep.clone()];
    st.start_coordinator();
    let mut cmd = Command::new(bin("gpm-worker"));
    cmd.args(["--id", "behind-router", "--connect", &router_ep])
        .args(["--host-id", "elsewhere"]);
    st.start_worker_cmd("behind-router", cmd);
    st.fly_tiny_mission();
    let wlog = st.worker("behind-router").log_text();
    assert!(wlog.contains("4 legs solved"), "{}", st.logs());
    assert!(router.alive());
}
