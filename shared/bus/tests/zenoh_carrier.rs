//! The zenoh carrier on loopback: a leg job out and its reply back through a queryable, and
//! garbage answered with a rejection. Free port, no multicast, a timeout on every wait.

use std::time::Duration;
use uavmp_bus::{LegDone, LegJob, LegReply, WireNode, decode, encode, keys, net};
use zenoh::Wait;

#[test]
fn a_job_and_its_reply_cross_the_carrier() {
    let (server, client) = net::loopback_pair(Duration::from_secs(5)).unwrap();
    let key = keys::worker_jobs("t1");
    let q = server.declare_queryable(&key).wait().unwrap();
    let worker = std::thread::spawn(move || {
        for _ in 0..2 {
            let query = q.recv_timeout(Duration::from_secs(10)).unwrap().unwrap();
            let reply = match decode::<LegJob>(&net::bytes_of(query.payload())) {
                Ok(j) => LegReply::Done(LegDone {
                    mission_id: j.mission_id,
                    leg: j.leg,
                    attempt: j.attempt,
                    worker: "t1".into(),
                    leg_json: "{}".into(),
                    local: false,
                }),
                Err(e) => LegReply::Rejected {
                    reason: e.to_string(),
                },
            };
            query
                .reply(query.key_expr().clone(), encode(&reply).unwrap())
                .wait()
                .unwrap();
        }
    });
    // The client learns of the queryable asynchronously: retry until it answers.
    let job = LegJob {
        mission_id: "m".into(),
        leg: 7,
        attempt: 1,
        mission_json: "{}".into(),
        uav: 1,
        index: 0,
        from: WireNode::Entry(1),
        to: WireNode::Exit(1),
        guess: "ci".into(),
        host: String::new(),
    };
    let mut answer = None;
    for _ in 0..50 {
        if let Some(r) =
            net::get_once(&client, &key, encode(&job).unwrap(), Duration::from_secs(5)).unwrap()
        {
            answer = Some(r);
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let reply: LegReply = decode(&answer.expect("a reply").unwrap()).unwrap();
    assert!(matches!(reply, LegReply::Done(d) if d.leg == 7));
    let garbage = net::get_once(&client, &key, vec![0xff; 13], Duration::from_secs(5))
        .unwrap()
        .expect("a reply")
        .unwrap();
    assert!(matches!(
        decode::<LegReply>(&garbage).unwrap(),
        LegReply::Rejected { .. }
    ));
    worker.join().unwrap();
}
