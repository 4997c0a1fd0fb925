//! The stack as users run it: real coordinator and gpm-worker processes on a loopback port,
//! missions through the zenoh front door and the `uavmp` CLI, workers and the coordinator
//! killed mid-mission, bad input on every port. A 2-UAV, 2-target mission keeps it short.

use std::time::Duration;
use uavmp_bus::keys;
use uavmp_system_tests::*;
use zenoh::Wait;

#[test]
fn a_mission_through_the_cli_matches_uavmp_plan() {
    let mut st = Stack::new("cli");
    st.start_coordinator();
    st.start_worker("a");
    st.start_worker("b");
    let out = st.dir.join("remote");
    let (stdout, remote) = st.submit_and_wait(&tiny_mission(), &out, &[]);
    let id = stdout.lines().next().unwrap().trim().to_string();
    let local = plan_in_process(&tiny_mission(), &st.dir.join("local"));
    assert_same_plan(&local, &remote);
    assert_eq!(leg_keys(&remote), vec![(1, 0), (1, 1), (2, 0), (2, 1)]);
    for k in 0..2 {
        assert!(out.join(format!("leg-uav1-{k}.csv")).exists());
    }
    // status and result as separate commands
    let o = st.uavmp(&["status", &id]);
    assert!(o.status.success());
    let status: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(status["state"], "done");
    assert_eq!(status["legs_done"], 4);
    assert_eq!(status["legs_total"], 4);
    let o = st.uavmp(&["result", &id]);
    assert!(o.status.success());
    let again: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(again["legs"], remote["legs"]);
    let o = st.uavmp(&["status", "no-such-mission"]);
    assert!(!o.status.success());
    // same host: the trajectories came back through iceoryx2 shared memory
    let wlogs = st.worker("a").log_text() + &st.worker("b").log_text();
    assert!(wlogs.contains("trajectory via iceoryx2"), "{wlogs}");
    // ... and the graph went from the edge-cost process to the assigner the same way
    let assigner = st.stages[1].log_text();
    assert!(assigner.contains("graph via iceoryx2"), "{assigner}");
}

#[test]
fn bad_input_on_every_port_is_refused_and_the_stack_keeps_serving() {
    let mut st = Stack::new("bad");
    st.start_coordinator();
    st.start_worker("w");
    let s = st.client();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("malformed", b"{\"name\": \"x\", ".to_vec(), "submission"),
        ("empty", Vec::new(), "empty submission"),
        ("not utf-8", vec![0xff, 0xfe, 0x00, 0x41], "UTF-8"),
        ("oversized", vec![b' '; (4 << 20) + 10], "limit"),
        (
            "wrong type",
            std::fs::read_to_string(tiny_mission())
                .unwrap()
                .replacen("\"lambda\": 0.5", "\"lambda\": \"half\"", 1)
                .into_bytes(),
            "lambda",
        ),
        ("a number", b"42".to_vec(), "submission"),
    ];
    for (what, payload, expected) in cases {
        let v = submit(&s, &payload);
        let e = v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{what}: no error in {v}"));
        assert!(
            e.contains(expected),
            "{what}: {e:?} does not mention {expected:?}"
        );
    }
    let v = ask(
        &s,
        "uavmp/clients/client/missions/nope/status",
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(v["error"].as_str().unwrap().contains("no mission"));
    let v = ask(
        &s,
        "uavmp/clients/client/x/y/z",
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(v["error"].is_string());
    // garbage on the internal keys: the worker's job queryable and the workers' liveliness space
    for junk in [vec![0u8; 3], vec![0xff; 100], b"{\"leg\": 1}".to_vec()] {
        let r =
            uavmp_bus::net::get_once(&s, &keys::worker_jobs("w"), junk, Duration::from_secs(10))
                .unwrap()
                .expect("the worker answers")
                .unwrap();
        let reply: uavmp_bus::LegReply = uavmp_bus::decode(&r).unwrap();
        assert!(matches!(reply, uavmp_bus::LegReply::Rejected { .. }));
    }
    // ... and the stage processes' job queryables
    let port = st.port;
    for junk in [vec![0u8; 3], vec![0xff; 100], b"{\"mission\": 1}".to_vec()] {
        for stage in [keys::Stage::EdgeCost, keys::Stage::Assigner] {
            let key = stage.jobs(&format!("{}-{port}", stage.name()));
            let r = uavmp_bus::net::get_once(&s, &key, junk.clone(), Duration::from_secs(10))
                .unwrap()
                .unwrap_or_else(|| panic!("{key} answers"))
                .unwrap();
            let rejected = match stage {
                keys::Stage::EdgeCost => matches!(
                    uavmp_bus::decode::<uavmp_bus::GraphReply>(&r).unwrap(),
                    uavmp_bus::GraphReply::Rejected { .. }
                ),
                keys::Stage::Assigner => matches!(
                    uavmp_bus::decode::<uavmp_bus::AssignReply>(&r).unwrap(),
                    uavmp_bus::AssignReply::Rejected { .. }
                ),
            };
            assert!(rejected, "{key} took garbage");
        }
    }
    let token = s
        .liveliness()
        .declare_token("uavmp/workers/bogus-not-a-worker")
        .wait()
        .unwrap();
    // A stage token whose key names no valid process: planning must not trip over it.
    let _stage_token = s
        .liveliness()
        .declare_token("uavmp/assigner/some-host/not!an!id")
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    drop(token);
    // still serving: a good mission completes with every leg
    let v = submit(&s, &std::fs::read(tiny_mission()).unwrap());
    let id = v["mission_id"].as_str().expect("accepted").to_string();
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    assert_eq!(leg_keys(&result(&s, &id)).len(), 4);
    let stats = ask(
        &s,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(
        stats["rejected_submissions"].as_u64().unwrap() >= 6,
        "{stats}"
    );
    assert!(st.coordinator.as_mut().unwrap().alive());
    assert!(st.worker("w").alive());
    assert!(st.worker("w").log_text().contains("jobs rejected"));
    for p in &mut st.stages {
        assert!(p.alive());
        assert!(
            p.log_text().contains("rejected (3 so far)"),
            "{}",
            p.log_text()
        );
    }
}

#[test]
fn a_worker_killed_mid_leg_loses_no_leg() {
    let mut st = Stack::new("kill");
    st.start_coordinator();
    st.start_worker("doomed");
    // A tiny leg is solved in a few ms, sooner than a log can be watched: the only worker is
    // frozen before the mission comes, so its first leg is still in flight when it is killed.
    st.worker("doomed").freeze();
    let s = st.client();
    let id = submit_tiny(&s);
    assert!(
        st.wait_dispatched(&id, 0, Duration::from_secs(120)),
        "{}",
        st.logs()
    );
    let clog = st.coordinator.as_ref().unwrap().log_text();
    assert!(!clog.contains("worker doomed is gone"), "{clog}");
    st.worker("doomed").kill();
    st.start_worker("rescuer");
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    let r = result(&s, &id);
    assert_eq!(leg_keys(&r), vec![(1, 0), (1, 1), (2, 0), (2, 1)]);
    let clog = st.coordinator.as_ref().unwrap().log_text();
    assert!(
        clog.contains(&format!("leg 0 of {id} on doomed:")) && clog.contains("dispatching again"),
        "{clog}"
    );
    assert!(clog.contains("worker doomed is gone"), "{clog}");
    let local = plan_in_process(&tiny_mission(), &st.dir.join("local"));
    assert_same_plan(&local, &r);
}

#[test]
fn a_restarted_coordinator_finishes_the_missions_it_accepted() {
    let mut st = Stack::new("restart");
    st.start_coordinator();
    st.start_worker("w");
    // The worker is frozen so that the mission cannot finish before its coordinator dies.
    st.worker("w").freeze();
    let s = st.client();
    let id = submit_tiny(&s);
    assert!(
        st.wait_dispatched(&id, 0, Duration::from_secs(120)),
        "{}",
        st.logs()
    );
    st.coordinator.as_mut().unwrap().kill();
    std::thread::sleep(Duration::from_millis(300));
    st.start_coordinator();
    st.worker("w").resume();
    let clog = st.coordinator.as_ref().unwrap().log_text();
    assert!(
        clog.contains(&format!("resuming mission {id} (0/4 legs stored)")),
        "{clog}"
    );
    let s = st.client();
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    let r = result(&s, &id);
    assert_eq!(leg_keys(&r), vec![(1, 0), (1, 1), (2, 0), (2, 1)]);
    let local = plan_in_process(&tiny_mission(), &st.dir.join("local"));
    assert_same_plan(&local, &r);
}

#[test]
fn a_stuck_worker_times_out_and_a_lying_worker_is_quarantined() {
    let mut st = Stack::new("liars");
    st.coordinator_args = vec!["--leg-timeout-s".into(), "2".into()];
    st.start_coordinator();
    // Two fake workers in this process: one holds every job without answering, one answers
    // garbage. Neither may cost the mission a leg.
    let fake = st.client();
    let (stuck_q, _t1) = fake_worker(&fake, "stuck");
    let (liar_q, _t2) = fake_worker(&fake, "liar");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let fakes = std::thread::spawn(move || {
        let mut held = Vec::new();
        let mut lies = 0;
        while !stop2.load(std::sync::atomic::Ordering::SeqCst) {
            if let Ok(Some(q)) = stuck_q.recv_timeout(Duration::from_millis(50)) {
                held.push(q);
            }
            if let Ok(Some(q)) = liar_q.try_recv() {
                let _ = q
                    .reply(q.key_expr().clone(), vec![0xde, 0xad, 0xbe, 0xef])
                    .wait();
                lies += 1;
            }
        }
        (held.len(), lies)
    });
    let c = st.coordinator.as_mut().unwrap();
    assert!(
        c.wait_for("worker stuck is up", Duration::from_secs(30)),
        "{}",
        c.log_text()
    );
    assert!(
        c.wait_for("worker liar is up", Duration::from_secs(30)),
        "{}",
        c.log_text()
    );
    let s = st.client();
    let id = submit_tiny(&s);
    // the honest worker joins once the fakes have had their chance at the first legs
    assert!(
        st.coordinator
            .as_mut()
            .unwrap()
            .wait_for("worker liar quarantined", Duration::from_secs(60)),
        "{}",
        st.logs()
    );
    st.start_worker("honest");
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    assert_eq!(
        leg_keys(&result(&s, &id)),
        vec![(1, 0), (1, 1), (2, 0), (2, 1)]
    );
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let (held, lies) = fakes.join().unwrap();
    assert!(
        held >= 1 && lies >= 1,
        "held {held}, lies {lies}\n{}",
        st.logs()
    );
    let clog = st.coordinator.as_ref().unwrap().log_text();
    assert!(clog.contains("timed out"), "{clog}");
    let stats = ask(
        &s,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(stats["rejected_internal"].as_u64().unwrap() >= 1, "{stats}");
}

#[test]
fn a_mission_waits_for_a_missing_assigner_and_a_new_one_finishes_it() {
    let mut st = Stack::new("stage-restart");
    st.start_coordinator();
    st.start_worker("w");
    // SIGKILL the assigner: its token goes, its iceoryx2 service is left behind.
    st.stages[1].kill();
    let s = st.client();
    let v = submit(&s, &std::fs::read(tiny_mission()).unwrap());
    let id = v["mission_id"].as_str().expect("accepted").to_string();
    std::thread::sleep(Duration::from_secs(2));
    let stt = ask(
        &s,
        &keys::status(CLIENT, &id),
        Vec::new(),
        Duration::from_secs(10),
    );
    assert_eq!(stt["state"], "planning", "{stt}");
    let c = st.coordinator.as_mut().unwrap();
    assert!(
        c.wait_for("no assigner process is alive", Duration::from_secs(30)),
        "{}",
        c.log_text()
    );
    let id2 = format!("assigner2-{}", st.port);
    let mut cmd = std::process::Command::new(bin("assigner"));
    cmd.args(["--id", &id2, "--connect", &st.endpoint()]);
    let mut p = Proc::spawn(&mut cmd, st.dir.join("assigner2.log"));
    assert!(
        p.wait_for("ready", Duration::from_secs(60)),
        "{}",
        p.log_text()
    );
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    assert_eq!(leg_keys(&result(&s, &id)).len(), 4);
    assert!(
        p.log_text().contains("graph via iceoryx2"),
        "{}",
        p.log_text()
    );
    st.stages.push(p);
}

/// A worker that solves its jobs for real, then forges the answer: a faster time by
/// squeezing the control history, or samples drawn away from where the controls lead —
/// claimed `converged` either way. The coordinator's own flight must refuse both, count
/// them, and let an honest worker finish the mission.
#[test]
fn forged_legs_are_refused_and_honest_workers_finish_the_mission() {
    use uavmp_bus::{LegDone, LegJob, LegReply, decode, encode};
    let mut st = Stack::new("forger");
    st.start_coordinator();
    let fake = st.client();
    let (q, _t) = fake_worker(&fake, "forger");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let forger = std::thread::spawn(move || {
        let mut forged = 0;
        let mut cache = std::collections::HashMap::new();
        while !stop2.load(std::sync::atomic::Ordering::SeqCst) {
            let Ok(Some(query)) = q.recv_timeout(Duration::from_millis(50)) else {
                continue;
            };
            let bytes = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            let job: LegJob = decode(&bytes).unwrap();
            let leg = uavmp_gpm_worker::solve_job(&job, &mut cache).unwrap();
            let mut v = serde_json::to_value(&leg).unwrap();
            if forged % 2 == 0 {
                for key in ["control_history", "samples"] {
                    for t in v["trajectory"][key]["t_s"].as_array_mut().unwrap() {
                        *t = (t.as_f64().unwrap() * 0.97).into();
                    }
                }
                let tf = v["trajectory"]["t_f_s"].as_f64().unwrap();
                v["trajectory"]["t_f_s"] = (tf * 0.97).into();
            } else {
                let x = v["trajectory"]["samples"]["state"][3][0].as_f64().unwrap();
                v["trajectory"]["samples"]["state"][3][0] = (x + 400.0).into();
            }
            v["trajectory"]["status"] = "converged".into();
            let reply = LegReply::Done(LegDone {
                mission_id: job.mission_id.clone(),
                leg: job.leg,
                attempt: job.attempt,
                worker: "forger".into(),
                leg_json: v.to_string(),
                local: false,
            });
            let _ = query
                .reply(query.key_expr().clone(), encode(&reply).unwrap())
                .wait();
            forged += 1;
        }
        forged
    });
    let c = st.coordinator.as_mut().unwrap();
    assert!(
        c.wait_for("worker forger is up", Duration::from_secs(30)),
        "{}",
        c.log_text()
    );
    let s = st.client();
    let id = submit_tiny(&s);
    assert!(
        st.coordinator.as_mut().unwrap().wait_for(
            "refused by the coordinator's check",
            Duration::from_secs(120)
        ),
        "{}",
        st.logs()
    );
    st.start_worker("honest");
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let forged = forger.join().unwrap();
    assert!(forged >= 1);
    let r = result(&s, &id);
    assert_eq!(r["all_legs_converged"], true, "{}", st.logs());
    for l in r["legs"].as_array().unwrap() {
        let c = &l["coordinator_check"];
        assert_eq!(c["flyable"], true, "{l}");
        assert!(c["max_sample_difference_m"].as_f64().unwrap() < 0.5, "{c}");
        assert!(c["end_position_error_m"].as_f64().unwrap() < 12.0, "{c}");
    }
    let stats = ask(
        &s,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(
        stats["legs_refused_by_check"].as_u64().unwrap() >= 1,
        "{stats}"
    );
    println!("forged answers: {forged}; {stats}");
}

/// Mission ids are 128 random bits; a submission under an idempotency key seen before gets
/// the same id, also after a restart of the coordinator; a changed mission under a used key
/// is refused.
#[test]
fn ids_are_random_and_idempotency_keys_hold_across_restarts() {
    let mut st = Stack::new("idem");
    st.start_coordinator();
    let s = st.client();
    let text = std::fs::read(tiny_mission()).unwrap();
    // Asked until the front door answers (a session may not know the queryable yet).
    let with_key_as =
        |s: &zenoh::Session, client: &str, text: &[u8], key: &str| -> serde_json::Value {
            let t0 = std::time::Instant::now();
            loop {
                let r = uavmp_bus::net::get_once_with(
                    s,
                    &keys::submit(client),
                    text.to_vec(),
                    Some(key.as_bytes().to_vec()),
                    Duration::from_secs(30),
                )
                .unwrap();
                match r {
                    Some(r) => return serde_json::from_slice(&r.unwrap_or_else(|e| e)).unwrap(),
                    None if t0.elapsed() < Duration::from_secs(30) => {
                        std::thread::sleep(Duration::from_millis(100))
                    }
                    None => panic!("no answer"),
                }
            }
        };
    let with_key = |s: &zenoh::Session, text: &[u8], key: &str| with_key_as(s, CLIENT, text, key);
    let a = with_key(&s, &text, "client-7:job-1")["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    let b = with_key(&s, &text, "client-7:job-1")["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(a, b, "the same key made two missions");
    // Keys are per client: another client's key of the same text is its own mission.
    let other = with_key_as(&s, "bob", &text, "client-7:job-1");
    assert!(
        other["mission_id"].is_string() && other["mission_id"] != a.as_str(),
        "{other}"
    );
    let c = submit(&s, &text)["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    let d = submit(&s, &text)["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        c != d && c != a,
        "without a key each submission is a mission: {a} {c} {d}"
    );
    for id in [&a, &c, &d] {
        assert!(
            id.len() == 33 && id[1..].bytes().all(|x| x.is_ascii_hexdigit()),
            "{id} is not m + 128 random bits"
        );
    }
    let mut changed: serde_json::Value = serde_json::from_slice(&text).unwrap();
    changed["name"] = "changed".into();
    let e = with_key(&s, changed.to_string().as_bytes(), "client-7:job-1");
    assert!(
        e["error"]
            .as_str()
            .unwrap()
            .contains("was used for another mission"),
        "{e}"
    );
    let e = with_key(&s, &text, "no spaces allowed");
    assert!(
        e["error"].as_str().unwrap().contains("idempotency key"),
        "{e}"
    );
    // The key is kept with the mission: a restarted coordinator still knows it.
    st.coordinator.as_mut().unwrap().kill();
    st.start_coordinator();
    let s = st.client();
    let again = with_key(&s, &text, "client-7:job-1")["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(again, a);
}

/// 200 fake worker tokens with nothing behind them: the coordinator serves at most
/// --max-workers of them at a time (one thread each), quarantines those that answer no job,
/// and an honest worker that came late still gets a place and finishes the mission.
#[test]
fn fake_worker_tokens_cannot_crowd_out_an_honest_worker() {
    let mut st = Stack::new("tokens");
    st.coordinator_args = vec!["--max-workers".into(), "16".into()];
    st.start_coordinator();
    let fake = st.client();
    let tokens: Vec<_> = (0..200)
        .map(|i| {
            fake.liveliness()
                .declare_token(keys::worker(&format!("fake-{i}")))
                .wait()
                .unwrap()
        })
        .collect();
    let s = st.client();
    std::thread::sleep(Duration::from_secs(2));
    let stats = ask(
        &s,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(stats["workers"].as_array().unwrap().len() <= 16, "{stats}");
    assert!(stats["workers_refused"].as_u64().unwrap() >= 184, "{stats}");
    let pid = st.coordinator.as_ref().unwrap().child.id();
    let threads = |pid: u32| -> usize {
        let text = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        text.lines()
            .find_map(|l| l.strip_prefix("Threads:"))
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or(0)
    };
    let before = threads(pid);
    let id = submit_tiny(&s);
    st.start_worker("honest");
    let stt = wait_done(&s, &id, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}\n{}", st.logs());
    let after = threads(pid);
    let stats = ask(
        &s,
        keys::COORDINATOR_STATS,
        Vec::new(),
        Duration::from_secs(10),
    );
    println!("coordinator threads {before} → {after}; {stats}");
    assert!(after < before + 20, "threads grew from {before} to {after}");
    assert!(
        stats["workers_in_quarantine"].as_u64().unwrap() >= 1,
        "{stats}"
    );
    drop(tokens);
}

/// A large mission submitted first does not hold a small one behind all its legs: missions
/// take turns for the worker. Beyond --max-missions-per-client of one client, and beyond
/// --max-missions in all, a submission is refused as busy, with the numbers; a client does
/// not see another's missions.
#[test]
fn a_small_mission_is_not_stuck_behind_a_large_one_and_busy_is_said() {
    let mut st = Stack::new("fair");
    st.coordinator_args = vec![
        "--max-missions".into(),
        "3".into(),
        "--max-missions-per-client".into(),
        "2".into(),
    ];
    st.start_coordinator();
    let s = st.client();
    let big_text = std::fs::read(repo_root().join("missions/paper-3uav-5tgt.json")).unwrap();
    let big = submit(&s, &big_text)["mission_id"]
        .as_str()
        .unwrap()
        .to_string();
    let small = submit_tiny(&s);
    let tiny = std::fs::read(tiny_mission()).unwrap();
    let busy = submit(&s, &tiny);
    assert_eq!(busy["busy"], true, "{busy}");
    assert!(
        busy["error"]
            .as_str()
            .unwrap()
            .contains("the limit per client is 2"),
        "{busy}"
    );
    assert_eq!(busy["client"], CLIENT, "{busy}");
    // Another client still gets in, up to the limit of the stack.
    let bobs = submit_as(&s, "bob", &tiny)["mission_id"]
        .as_str()
        .expect("bob's mission is accepted")
        .to_string();
    let busy = submit_as(&s, "carol", &tiny);
    assert_eq!(busy["busy"], true, "{busy}");
    assert!(
        busy["error"].as_str().unwrap().contains("the limit is 3"),
        "{busy}"
    );
    // Bob asks for the first client's mission in his namespace: it does not exist for him.
    for key in [keys::status("bob", &small), keys::result("bob", &small)] {
        let v = ask(&s, &key, Vec::new(), Duration::from_secs(10));
        assert!(
            v["error"].as_str().unwrap().contains("no mission"),
            "{key}: {v}"
        );
    }
    let b = ask(
        &s,
        &keys::status("bob", &bobs),
        Vec::new(),
        Duration::from_secs(10),
    );
    assert!(b["state"].is_string(), "{b}");
    // Both planned before the worker comes, so that the queue holds both missions' legs.
    for id in [&big, &small] {
        let t0 = std::time::Instant::now();
        loop {
            let stt = ask(
                &s,
                &keys::status(CLIENT, id),
                Vec::new(),
                Duration::from_secs(10),
            );
            if stt["state"] == "running" {
                break;
            }
            assert!(t0.elapsed() < Duration::from_secs(60), "{stt}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    st.start_worker("only");
    let stt = wait_done(&s, &small, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}");
    let b = ask(
        &s,
        &keys::status(CLIENT, &big),
        Vec::new(),
        Duration::from_secs(10),
    );
    assert_eq!(
        b["state"], "running",
        "the large mission finished first: {b}"
    );
    assert!(
        b["legs_done"].as_u64().unwrap() < 8,
        "the small mission waited for every leg of the large one: {b}"
    );
    let stt = wait_done(&s, &big, Duration::from_secs(300));
    assert_eq!(stt["state"], "done", "{stt}");
    // Room again (bob's mission is done by now or still running: one place is free).
    let again = submit(&s, &std::fs::read(tiny_mission()).unwrap());
    assert!(again["mission_id"].is_string(), "{again}");
}

/// The bytes of missions in flight are bounded too (each is held in memory and sent with
/// every job): a submission that would pass the limit is refused as busy, with the numbers.
#[test]
fn the_bytes_of_missions_in_flight_are_bounded() {
    let text = std::fs::read(tiny_mission()).unwrap();
    let mut st = Stack::new("bytes");
    st.coordinator_args = vec![
        "--max-inflight-bytes".into(),
        (text.len() * 3 / 2).to_string(),
    ];
    st.start_coordinator();
    let s = st.client();
    let first = submit(&s, &text);
    assert!(first["mission_id"].is_string(), "{first}");
    let second = submit(&s, &text);
    assert_eq!(second["busy"], true, "{second}");
    assert_eq!(
        second["bytes_in_flight"].as_u64().unwrap() as usize,
        text.len(),
        "{second}"
    );
}

/// A leg that two workers refuse (as a solver panic would make every worker refuse it)
/// fails its mission with the reason, after one try elsewhere, not after every attempt; one
/// worker's refusals alone do not fail a mission.
#[test]
fn a_leg_refused_by_two_workers_fails_its_mission_with_the_reason() {
    use uavmp_bus::{LegReply, encode};
    let mut st = Stack::new("refusers");
    st.start_coordinator();
    let fake = st.client();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut threads = Vec::new();
    let mut tokens = Vec::new();
    for name in ["refuser-a", "refuser-b"] {
        let (q, t) = fake_worker(&fake, name);
        tokens.push(t);
        let stop = stop.clone();
        threads.push(std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                if let Ok(Some(query)) = q.recv_timeout(Duration::from_millis(50)) {
                    let r = LegReply::Rejected {
                        reason: "the solver panicked on this leg".into(),
                    };
                    let _ = query
                        .reply(query.key_expr().clone(), encode(&r).unwrap())
                        .wait();
                }
            }
        }));
    }
    let c = st.coordinator.as_mut().unwrap();
    for name in ["refuser-a", "refuser-b"] {
        assert!(c.wait_for(&format!("worker {name} is up"), Duration::from_secs(30)));
    }
    let s = st.client();
    let id = submit_tiny(&s);
    let t0 = std::time::Instant::now();
    let stt = wait_done(&s, &id, Duration::from_secs(120));
    assert_eq!(stt["state"], "failed", "{stt}");
    // Each leg went to the other worker at once: no quarantine had to end first.
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());
    let reason = stt["reason"].as_str().unwrap();
    assert!(
        reason.contains("refused by workers") && reason.contains("the solver panicked"),
        "{reason}"
    );
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    for t in threads {
        t.join().unwrap();
    }
    drop(tokens);
}

/// A message far beyond anything the coordinator accepts is dropped by zenoh before it is
/// buffered whole (the coordinator's max_message_size), and the front door goes on serving.
#[test]
fn an_oversized_submission_is_dropped_and_the_front_door_goes_on() {
    let mut st = Stack::new("oversized");
    st.start_coordinator();
    let s = st.client();
    let huge = vec![b' '; 64 << 20];
    let r =
        uavmp_bus::net::get_once(&s, &keys::submit(CLIENT), huge, Duration::from_secs(10)).unwrap();
    // Had the coordinator read it, it would say at once that it is over 4 MiB; zenoh's own
    // "Timeout" is all that comes back.
    let timed_out = match &r {
        None => true,
        Some(Err(e)) => e.as_slice() == b"Timeout",
        Some(Ok(_)) => false,
    };
    assert!(timed_out, "a 64 MiB message was answered: {r:?}");
    let v = submit(&s, &std::fs::read(tiny_mission()).unwrap());
    assert!(v["mission_id"].is_string(), "{v}");
    assert!(st.coordinator.as_mut().unwrap().alive());
}
