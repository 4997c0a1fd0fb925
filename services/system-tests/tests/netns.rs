//! A worker in its own network namespace, joined to the host by a veth pair and reachable
//! only over zenoh TCP, takes legs; an assigner with another host id gets its graph over
//! zenoh instead of shared memory. Needs root and `ip`; elsewhere the test prints why it
//! is skipped and passes.

use std::process::Command;
use uavmp_system_tests::*;

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

struct Netns {
    name: String,
    host_if: String,
}

impl Drop for Netns {
    fn drop(&mut self) {
        ip(&["link", "del", &self.host_if]);
        ip(&["netns", "del", &self.name]);
    }
}

#[test]
fn a_worker_in_another_network_namespace_takes_legs() {
    let tag = std::process::id() % 10_000;
    let ns = Netns {
        name: format!("uavmp-st-{tag}"),
        host_if: format!("uvh{tag}"),
    };
    let peer_if = format!("uvn{tag}");
    // A /30 per run keeps parallel runs apart.
    let (a, b) = (tag % 250, 1 + (tag / 250) % 250);
    let host_ip = format!("10.{b}.{a}.1");
    let ns_ip = format!("10.{b}.{a}.2");
    let made = ip(&["netns", "add", &ns.name])
        && ip(&[
            "link",
            "add",
            &ns.host_if,
            "type",
            "veth",
            "peer",
            "name",
            &peer_if,
        ])
        && ip(&["link", "set", &peer_if, "netns", &ns.name])
        && ip(&["addr", "add", &format!("{host_ip}/30"), "dev", &ns.host_if])
        && ip(&["link", "set", &ns.host_if, "up"])
        && ip(&[
            "netns",
            "exec",
            &ns.name,
            "ip",
            "addr",
            "add",
            &format!("{ns_ip}/30"),
            "dev",
            &peer_if,
        ])
        && ip(&[
            "netns", "exec", &ns.name, "ip", "link", "set", &peer_if, "up",
        ])
        && ip(&["netns", "exec", &ns.name, "ip", "link", "set", "lo", "up"]);
    if !made {
        println!(
            "SKIPPED: cannot make a network namespace with a veth pair here (needs root and iproute2)"
        );
        return;
    }
    let mut st = Stack::new("netns");
    let remote_ep = format!("tcp/{host_ip}:{}", st.port);
    st.extra_listen.push(remote_ep.clone());
    // An assigner that says it is on another host: the graph must then travel by zenoh.
    st.assigner_args = vec!["--host-id".into(), "elsewhere".into()];
    st.start_coordinator();
    // The namespace has no route to 127.0.0.1 of the host: only the veth address works.
    let mut cmd = Command::new("ip");
    cmd.args(["netns", "exec", &ns.name])
        .arg(bin("gpm-worker"))
        .args(["--id", "far", "--connect", &remote_ep])
        // another host for the carrier choice too: its trajectories come back by zenoh
        .args(["--host-id", "elsewhere"]);
    st.start_worker_cmd("far", cmd);
    st.fly_tiny_mission();
    let wlog = st.worker("far").log_text();
    assert!(wlog.contains("4 legs solved"), "{}", st.logs());
    assert!(
        wlog.contains("trajectory via zenoh") && !wlog.contains("via iceoryx2"),
        "{wlog}"
    );
    let alog = st.stages[1].log_text();
    assert!(alog.contains("graph via zenoh"), "{alog}");
}
