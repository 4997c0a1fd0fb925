//! The stack secured as `orchestration/up.sh` starts it: a CA and certificates from
//! `uavmp certs`, every process on mutual TLS. A mission goes through; a client without a
//! certificate, one with a certificate of another CA and one speaking plain TCP are refused;
//! the coordinator will not listen in plain TCP beyond loopback without --insecure.

use std::process::Command;
use std::time::Duration;
use uavmp_system_tests::*;

fn uavmp(args: &[&str]) -> std::process::Output {
    Command::new(bin("uavmp")).args(args).output().unwrap()
}

/// A secured stack on a free port: `uavmp certs` for `names` (all five roles when empty),
/// the coordinator, edge-cost, assigner and one worker on their own certificates.
struct TlsStack {
    dir: std::path::PathBuf,
    port: u16,
    ep: String,
    certs: std::path::PathBuf,
    coordinator: Proc,
    procs: Vec<Proc>,
}

impl TlsStack {
    fn start(name: &str, names: &[&str]) -> TlsStack {
        let dir = scratch(name);
        let port = free_port();
        let ep = format!("tls/127.0.0.1:{port}");
        let certs = dir.join("certs");
        let o = uavmp(
            &[
                &["certs", "--dir", certs.to_str().unwrap(), "--endpoint", &ep][..],
                names,
            ]
            .concat(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut st = TlsStack {
            coordinator: Self::coordinator_in(&dir, &certs, "coordinator.log"),
            dir,
            port,
            ep,
            certs,
            procs: Vec::new(),
        };
        for (b, name, id) in [
            ("edge-cost", "edge-cost", format!("ec-{port}")),
            ("assigner", "assigner", format!("as-{port}")),
            ("gpm-worker", "worker", format!("w-{port}")),
        ] {
            let mut p = Proc::spawn(
                Command::new(bin(b))
                    .arg("-c")
                    .arg(st.cfg(name))
                    .args(["--id", &id]),
                st.dir.join(format!("{b}.log")),
            );
            assert!(
                p.wait_for("ready", Duration::from_secs(60)),
                "{}",
                p.log_text()
            );
            st.procs.push(p);
        }
        assert!(
            st.coordinator
                .wait_for(&format!("worker w-{port} is up"), Duration::from_secs(30)),
            "{}",
            st.coordinator.log_text()
        );
        st
    }

    fn coordinator_in(dir: &std::path::Path, certs: &std::path::Path, log: &str) -> Proc {
        let mut c = Proc::spawn(
            Command::new(bin("coordinator"))
                .arg("-c")
                .arg(certs.join("zenoh-coordinator.json5"))
                .arg("--state-dir")
                .arg(dir.join("state")),
            dir.join(log),
        );
        assert!(
            c.wait_for("coordinator ready", Duration::from_secs(60)),
            "{}",
            c.log_text()
        );
        c
    }

    fn cfg(&self, name: &str) -> std::path::PathBuf {
        self.certs.join(format!("zenoh-{name}.json5"))
    }
}

#[test]
fn a_mutually_authenticated_stack_serves_its_clients_and_refuses_others() {
    let mut t = TlsStack::start("tls", &[]);
    let (dir, port, ep, certs) = (t.dir.clone(), t.port, t.ep.clone(), t.certs.clone());
    let cfg = |name: &str| {
        certs
            .join(format!("zenoh-{name}.json5"))
            .display()
            .to_string()
    };
    // A client with its certificate plans a mission end to end.
    let out = dir.join("out");
    let o = uavmp(&[
        "submit",
        tiny_mission().to_str().unwrap(),
        "-c",
        &cfg("client"),
        "--wait",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        t.coordinator.log_text()
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(r["all_legs_converged"], true);
    // No certificate: TLS without client authentication is refused.
    let o = uavmp(&["status", "m1", "-e", &ep, "--timeout-s", "3"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cannot reach"),
        "{o:?}"
    );
    // A certificate from another CA.
    let other = dir.join("other-ca");
    let o = uavmp(&[
        "certs",
        "--dir",
        other.to_str().unwrap(),
        "--endpoint",
        &ep,
        "client",
    ]);
    assert!(o.status.success());
    let o = uavmp(&[
        "status",
        "m1",
        "-c",
        other.join("zenoh-client.json5").to_str().unwrap(),
        "--timeout-s",
        "3",
    ]);
    assert!(!o.status.success(), "a foreign CA's client was let in");
    // Plain TCP on the TLS port.
    let o = uavmp(&[
        "status",
        "m1",
        "-e",
        &format!("tcp/127.0.0.1:{port}"),
        "--timeout-s",
        "3",
    ]);
    assert!(!o.status.success());
    // The CA is made once: identities added later verify against the same ca.pem.
    let before = std::fs::read(certs.join("ca.pem")).unwrap();
    let o = uavmp(&[
        "certs",
        "--dir",
        certs.to_str().unwrap(),
        "--endpoint",
        &ep,
        "worker-b",
    ]);
    assert!(o.status.success());
    assert_eq!(before, std::fs::read(certs.join("ca.pem")).unwrap());
    // Its role is in the coordinator's access control once the coordinator reads the
    // rewritten configuration: restart it (the store keeps every mission).
    t.coordinator.kill();
    let mut coordinator = TlsStack::coordinator_in(&dir, &certs, "coordinator-2.log");
    let mut late = Proc::spawn(
        Command::new(bin("gpm-worker")).args([
            "-c",
            &cfg("worker-b"),
            "--id",
            &format!("wb-{port}"),
        ]),
        dir.join("worker-b.log"),
    );
    assert!(
        coordinator.wait_for(&format!("worker wb-{port} is up"), Duration::from_secs(30)),
        "{}",
        late.log_text()
    );
    late.kill();
}

#[test]
fn plain_tcp_beyond_loopback_needs_insecure() {
    let dir = scratch("insecure");
    let mut p = Proc::spawn(
        Command::new(bin("coordinator"))
            .args(["-l", "tcp/0.0.0.0:0", "--state-dir"])
            .arg(dir.join("state")),
        dir.join("coordinator.log"),
    );
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Ok(Some(s)) = p.child.try_wait() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the coordinator listens in plain TCP on every interface:\n{}",
            p.log_text()
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(!status.success());
    let e = p.log_text();
    assert!(e.contains("--insecure") && e.contains("TLS"), "{e}");
}

/// Zenoh access control on the coordinator, by certificate common name (written by
/// `uavmp certs`): a client may ask the front door and nothing else; workers and stages only
/// their own keys; the stats for operators only.
#[test]
fn access_control_keeps_every_identity_to_its_role() {
    use uavmp_bus::{ZenohArgs, keys, net};
    use zenoh::Wait;
    let names = [
        "coordinator",
        "edge-cost",
        "assigner",
        "worker",
        "client",
        "operator",
        "rogue",
    ];
    let t = TlsStack::start("acl", &names);
    let port = t.port;
    let cfg = |name: &str| t.cfg(name);
    let session = |name: &str| {
        net::open_session(
            &ZenohArgs {
                config: Some(cfg(name)),
                ..ZenohArgs::default()
            },
            Duration::from_secs(10),
        )
        .unwrap()
    };
    let short = Duration::from_secs(3);
    // A rogue client (a certificate of the CA, role client) tries every other role.
    let rogue = session("rogue");
    // Its queryables on the honest client's front door and on all of it.
    let front = rogue
        .declare_queryable(&keys::submit(CLIENT))
        .wait()
        .unwrap();
    let front_all = rogue
        .declare_queryable(keys::FRONT_DOOR_ALL)
        .wait()
        .unwrap();
    let jobs = rogue
        .declare_queryable(keys::worker_jobs("rogue"))
        .wait()
        .unwrap();
    let _token = rogue
        .liveliness()
        .declare_token(keys::worker("rogue"))
        .wait()
        .unwrap();
    let events = rogue
        .declare_subscriber(keys::FRONT_DOOR_ALL)
        .wait()
        .unwrap();
    let client_events = rogue
        .declare_subscriber(keys::client_all(CLIENT))
        .wait()
        .unwrap();
    assert!(
        net::get_once(&rogue, keys::COORDINATOR_STATS, Vec::new(), short)
            .unwrap()
            .is_none(),
        "a client read the stats"
    );
    std::thread::sleep(Duration::from_secs(1));
    // An honest client's mission goes to the coordinator, not to the rogue's queryable;
    // the client may follow its own mission's events.
    let client = session("client");
    let own_events = client
        .declare_subscriber(keys::client_all(CLIENT))
        .wait()
        .unwrap();
    let text = std::fs::read(tiny_mission()).unwrap();
    let r = net::get_once(
        &client,
        &keys::submit(CLIENT),
        text,
        Duration::from_secs(30),
    )
    .unwrap()
    .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&r.unwrap_or_else(|e| e)).unwrap();
    let id = v["mission_id"]
        .as_str()
        .expect("the coordinator answered")
        .to_string();
    let t0 = std::time::Instant::now();
    loop {
        let r = net::get_once(&client, &keys::status(CLIENT, &id), Vec::new(), short)
            .unwrap()
            .unwrap();
        let st: serde_json::Value = serde_json::from_slice(&r.unwrap_or_else(|e| e)).unwrap();
        if st["state"] == "done" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{st}");
        std::thread::sleep(Duration::from_millis(200));
    }
    assert!(
        front.try_recv().ok().flatten().is_none() && front_all.try_recv().ok().flatten().is_none(),
        "the rogue's front door got a query"
    );
    let mut seen_events = 0;
    while let Ok(Some(e)) = own_events.try_recv() {
        assert!(
            e.key_expr().as_str().contains(&id),
            "{}",
            e.key_expr().as_str()
        );
        seen_events += 1;
    }
    assert!(
        seen_events >= 2,
        "the client saw {seen_events} of its events"
    );
    // The rogue cannot read the client's mission, even knowing its id: no answer at all
    // (its own queryables gone, which would answer its own queries).
    front.undeclare().wait().unwrap();
    front_all.undeclare().wait().unwrap();
    for key in [keys::status(CLIENT, &id), keys::result(CLIENT, &id)] {
        assert!(
            net::get_once(&rogue, &key, Vec::new(), short)
                .unwrap()
                .is_none(),
            "the rogue read {key}"
        );
    }
    // In its own namespace the id names nothing.
    let r = net::get_once(&rogue, &keys::status("rogue", &id), Vec::new(), short)
        .unwrap()
        .expect("the rogue's own namespace is answered");
    let v: serde_json::Value = serde_json::from_slice(&r.unwrap_or_else(|e| e)).unwrap();
    assert!(v["error"].as_str().unwrap().contains("no mission"), "{v}");
    assert!(
        jobs.try_recv().ok().flatten().is_none(),
        "the rogue got a job"
    );
    assert!(
        events.try_recv().ok().flatten().is_none()
            && client_events.try_recv().ok().flatten().is_none(),
        "the rogue saw another client's events"
    );
    assert!(
        !t.coordinator.log_text().contains("worker rogue is up"),
        "{}",
        t.coordinator.log_text()
    );
    // The operator reads the stats; a worker's certificate cannot submit.
    let op = session("operator");
    let s = net::get_once(
        &op,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    )
    .unwrap()
    .expect("an operator reads the stats");
    let stats: serde_json::Value = serde_json::from_slice(&s.unwrap_or_else(|e| e)).unwrap();
    assert_eq!(
        stats["workers"],
        serde_json::json!([format!("w-{port}")]),
        "{stats}"
    );
    let w = session("worker");
    let text = std::fs::read(tiny_mission()).unwrap();
    assert!(
        net::get_once(&w, &keys::submit(CLIENT), text, short)
            .unwrap()
            .is_none(),
        "a worker's certificate submitted a mission"
    );
}

/// A TCP relay between a client and the coordinator that records every byte: over plain TCP
/// the mission's name is in the recording, over mutual TLS nothing of it is.
fn relay(to: u16) -> (u16, std::sync::Arc<std::sync::Mutex<Vec<u8>>>) {
    use std::io::{Read, Write};
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen2 = seen.clone();
    std::thread::spawn(move || {
        for c in l.incoming().flatten() {
            let Ok(s) = std::net::TcpStream::connect(("127.0.0.1", to)) else {
                continue;
            };
            for (mut a, mut b) in [(c.try_clone().unwrap(), s.try_clone().unwrap()), (s, c)] {
                let seen = seen2.clone();
                std::thread::spawn(move || {
                    let mut buf = [0u8; 65536];
                    while let Ok(n) = a.read(&mut buf) {
                        if n == 0 || b.write_all(&buf[..n]).is_err() {
                            break;
                        }
                        seen.lock().unwrap().extend_from_slice(&buf[..n]);
                    }
                    let _ = b.shutdown(std::net::Shutdown::Both);
                });
            }
        }
    });
    (port, seen)
}

fn marked_mission() -> Vec<u8> {
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tiny_mission()).unwrap()).unwrap();
    m["name"] = "EAVESDROP-MARKER-7f3a".into();
    m.to_string().into_bytes()
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

#[test]
fn an_eavesdropper_on_the_wire_reads_nothing_of_a_mission() {
    use uavmp_bus::{ZenohArgs, keys, net};
    let marker = b"EAVESDROP-MARKER-7f3a";
    // The control: plain TCP through the relay shows the mission in clear.
    let mut plain = Stack::new("eaves-plain");
    plain.start_coordinator();
    let (p, seen) = relay(plain.port);
    let s = net::open_session(
        &ZenohArgs {
            connect: vec![format!("tcp/127.0.0.1:{p}")],
            mode: Some("client".into()),
            ..ZenohArgs::default()
        },
        Duration::from_secs(10),
    )
    .unwrap();
    let v = submit(&s, &marked_mission());
    assert!(v["mission_id"].is_string(), "{v}");
    assert!(
        contains(&seen.lock().unwrap(), marker),
        "the plain-TCP control saw nothing"
    );
    // Mutual TLS through the same kind of relay.
    let dir = scratch("eaves-tls");
    let port = free_port();
    let ep = format!("tls/127.0.0.1:{port}");
    let certs = dir.join("certs");
    let o = uavmp(&["certs", "--dir", certs.to_str().unwrap(), "--endpoint", &ep]);
    assert!(o.status.success());
    let mut coordinator = Proc::spawn(
        Command::new(bin("coordinator"))
            .arg("-c")
            .arg(certs.join("zenoh-coordinator.json5"))
            .arg("--state-dir")
            .arg(dir.join("state")),
        dir.join("coordinator.log"),
    );
    assert!(coordinator.wait_for("coordinator ready", Duration::from_secs(60)));
    let (p, seen) = relay(port);
    let s = net::open_session(
        &ZenohArgs {
            config: Some(certs.join("zenoh-client.json5")),
            connect: vec![format!("tls/127.0.0.1:{p}")],
            ..ZenohArgs::default()
        },
        Duration::from_secs(10),
    )
    .unwrap();
    let v = submit(&s, &marked_mission());
    let id = v["mission_id"]
        .as_str()
        .expect("accepted through the relay")
        .to_string();
    let st = ask(
        &s,
        &keys::status(CLIENT, &id),
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(st["state"].is_string(), "{st}");
    let seen = seen.lock().unwrap();
    assert!(
        seen.len() > 1000,
        "the relay carried only {} bytes",
        seen.len()
    );
    for secret in [&marker[..], b"uavmp/clients", id.as_bytes()] {
        assert!(
            !contains(&seen, secret),
            "{:?} crossed the wire in clear",
            String::from_utf8_lossy(secret)
        );
    }
    println!(
        "relay recorded {} bytes of TLS; no mission text, key or id among them",
        seen.len()
    );
}
