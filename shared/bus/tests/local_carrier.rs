//! The iceoryx2 carrier in one process: a trajectory written in place by the publisher, read
//! in place by the subscriber, turned into the JSON members the worker left empty. Unique
//! service names per run; samples of other legs or attempts are skipped.

use uavmp_bus::local::{
    EMPTY_SERIES, SeriesRef, TrajHeader, TrajPublisher, TrajSubscriber, mission_hash, splice,
};

#[test]
fn a_trajectory_crosses_shared_memory_and_is_spliced_into_its_leg() {
    let worker = format!("test-{}", std::process::id());
    let sub = TrajSubscriber::create(&worker, "t").unwrap();
    let publ = TrajPublisher::create(&worker).unwrap();
    let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.1).collect();
    let state: Vec<Vec<f64>> = t
        .iter()
        .map(|x| (0..8).map(|k| x * k as f64 + 0.25).collect())
        .collect();
    let control: Vec<Vec<f64>> = t.iter().map(|x| vec![-x, 1e-300, f64::MAX]).collect();
    let series = SeriesRef {
        t_s: &t,
        state: &state,
        control: &control,
    };
    let small = SeriesRef {
        t_s: &t[..2],
        state: &state[..2],
        control: &control[..2],
    };
    let h = TrajHeader {
        mission_hash: mission_hash("m1"),
        leg: 3,
        attempt: 2,
        ..Default::default()
    };
    // a stale attempt first, then the one asked for
    publ.send(TrajHeader { attempt: 1, ..h }, &small, &small)
        .unwrap();
    publ.send(h, &small, &series).unwrap();
    let got = sub.take(h.mission_hash, 3, 2).unwrap().expect("the sample");
    #[derive(serde::Serialize)]
    struct S<'a> {
        t_s: &'a [f64],
        state: &'a [Vec<f64>],
        control: &'a [Vec<f64>],
    }
    let expect = |s: &SeriesRef| {
        serde_json::to_string(&S {
            t_s: s.t_s,
            state: s.state,
            control: s.control,
        })
        .unwrap()
    };
    assert_eq!(got.nodes, expect(&small));
    assert_eq!(got.samples, expect(&series));
    let leg = format!("{{\"a\":1,\"nodes\":{EMPTY_SERIES},\"b\":2,\"samples\":{EMPTY_SERIES}}}");
    let full = splice(&leg, &got).unwrap();
    let v: serde_json::Value = serde_json::from_str(&full).unwrap();
    assert_eq!(v["samples"]["t_s"].as_array().unwrap().len(), 3000);
    assert!(splice("{\"a\":1}", &got).is_err());
    assert!(sub.take(h.mission_hash, 3, 2).unwrap().is_none());
    // ragged columns are refused before anything is loaned
    let ragged = SeriesRef {
        t_s: &t[..2],
        state: &state[..1],
        control: &control[..2],
    };
    assert!(publ.send(h, &ragged, &small).is_err());
}
