//! A worker in its own network namespace, joined to the host by a veth pair and reachable
//! only over zenoh TCP, takes legs; an assigner with another host id gets its graph over
//! zenoh instead of shared memory. Needs root and `ip`; elsewhere the test prints why it
//! is skipped and passes.

use std::process::Command;
use std::time::Duration;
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

/// A network namespace joined to the host by a veth pair: (namespace, host address,
/// namespace address), or None where it cannot be made (not root, no iproute2).
fn netns(kind: &str) -> Option<(Netns, String, String)> {
    let tag = (std::process::id() + if kind == "tls" { 5_000 } else { 0 }) % 10_000;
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
        return None;
    }
    Some((ns, host_ip, ns_ip))
}

#[test]
fn a_worker_in_another_network_namespace_takes_legs() {
    let Some((ns, host_ip, _)) = netns("tcp") else {
        return;
    };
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

/// docs/deploy.md "Secured stack: mutual TLS between hosts", step by step, with the
/// namespace as host B: one CA, the coordinator's certificate naming the address host B
/// uses, host B holding only the CA certificate and its own certificate and configuration
/// (paths edited to where they now lie); the coordinator listens on that address with TLS
/// only. A client's mission is solved by host B's worker.
#[test]
fn two_hosts_with_their_own_certificates_plan_a_mission() {
    let Some((ns, host_ip, _)) = netns("tls") else {
        return;
    };
    let dir = scratch("two-hosts");
    let port = free_port();
    let ep = format!("tls/{host_ip}:{port}");
    let ca = dir.join("ca");
    let uavmp = |args: &[&str]| Command::new(bin("uavmp")).args(args).output().unwrap();
    let o = uavmp(&[
        "certs",
        "--dir",
        ca.to_str().unwrap(),
        "--host",
        &host_ip,
        "--endpoint",
        &ep,
        "coordinator",
        "edge-cost",
        "assigner",
        "client",
        "worker-host-b",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Host B gets four files; the paths in its configuration are edited to its folder.
    let b = dir.join("host-b");
    std::fs::create_dir_all(&b).unwrap();
    for f in [
        "ca.pem",
        "worker-host-b.pem",
        "worker-host-b-key.pem",
        "zenoh-worker-host-b.json5",
    ] {
        std::fs::copy(ca.join(f), b.join(f)).unwrap();
    }
    let cfg_b = b.join("zenoh-worker-host-b.json5");
    let canon = ca.canonicalize().unwrap();
    let text = std::fs::read_to_string(&cfg_b).unwrap();
    assert_eq!(text.matches(canon.to_str().unwrap()).count(), 3, "{text}");
    std::fs::write(
        &cfg_b,
        text.replace(canon.to_str().unwrap(), b.to_str().unwrap()),
    )
    .unwrap();
    let cfg = |n: &str| ca.join(format!("zenoh-{n}.json5"));
    let mut coordinator = Proc::spawn(
        Command::new(bin("coordinator"))
            .arg("-c")
            .arg(cfg("coordinator"))
            .arg("--state-dir")
            .arg(dir.join("state")),
        dir.join("coordinator.log"),
    );
    assert!(
        coordinator.wait_for("coordinator ready", Duration::from_secs(60)),
        "{}",
        coordinator.log_text()
    );
    let mut procs = Vec::new();
    for (bin_name, name) in [("edge-cost", "edge-cost"), ("assigner", "assigner")] {
        let mut p = Proc::spawn(
            Command::new(bin(bin_name))
                .arg("-c")
                .arg(cfg(name))
                .args(["--id", &format!("{name}-a")]),
            dir.join(format!("{name}.log")),
        );
        assert!(
            p.wait_for("ready", Duration::from_secs(60)),
            "{}",
            p.log_text()
        );
        procs.push(p);
    }
    // Host B: only its own folder, in its own network.
    let mut cmd = Command::new("ip");
    cmd.args(["netns", "exec", &ns.name])
        .arg(bin("gpm-worker"))
        .arg("-c")
        .arg(&cfg_b)
        .args(["--id", "host-b-1", "--host-id", "host-b"]);
    let worker = Proc::spawn(&mut cmd, dir.join("worker-host-b.log"));
    assert!(
        coordinator.wait_for("worker host-b-1 is up", Duration::from_secs(60)),
        "{}\n{}",
        coordinator.log_text(),
        worker.log_text()
    );
    let out = dir.join("out");
    let o = uavmp(&[
        "submit",
        tiny_mission().to_str().unwrap(),
        "-c",
        cfg("client").to_str().unwrap(),
        "--wait",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "{}\n{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        coordinator.log_text(),
        worker.log_text()
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(r["all_legs_converged"], true);
    let wlog = worker.log_text();
    assert!(
        wlog.contains("4 legs solved") && wlog.contains("trajectory via zenoh"),
        "{wlog}"
    );
    drop(procs);
}
