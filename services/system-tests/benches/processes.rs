//! Benchmark of the planner processes (`cargo bench -p uavmp-system-tests`): end-to-end
//! wall time of the article's mission through the zenoh front door with 1 and 2 workers,
//! legs per second, and the latency of a 1 MB graph through the stack's two carriers
//! (iceoryx2 on one host, zenoh TCP loopback across hosts). Prints a table for docs/benchmarks.md; asserts nothing about speed.
//! `-- --quick` uses the 2-UAV test mission instead of the article's.

use std::time::{Duration, Instant};
use uavmp_bus::graph::{EdgeRow, GraphHeader, GraphPublisher, GraphSubscriber};
use uavmp_bus::{AssignJob, decode, encode, net};
use uavmp_system_tests::*;
use zenoh::Wait;

fn mission_e2e(mission: &std::path::Path, workers: usize) -> (f64, usize) {
    let mut st = Stack::new(&format!("bench-{workers}"));
    st.start_coordinator();
    for k in 0..workers {
        st.start_worker(&format!("w{k}"));
    }
    let s = st.client();
    let text = std::fs::read(mission).unwrap();
    let t0 = Instant::now();
    let id = submit(&s, &text)["mission_id"]
        .as_str()
        .expect("accepted")
        .to_string();
    let stt = wait_done(&s, &id, Duration::from_secs(3600));
    let wall = t0.elapsed().as_secs_f64();
    assert_eq!(stt["state"], "done", "{stt}");
    let legs = result(&s, &id)["legs"].as_array().unwrap().len();
    (wall, legs)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A graph of about 1 MB: 26,214 edge rows of 40 bytes.
fn big_graph() -> Vec<EdgeRow> {
    (0..(1usize << 20) / std::mem::size_of::<EdgeRow>())
        .map(|k| EdgeRow {
            from_kind: 1,
            from_id: k as u32,
            to_kind: 1,
            to_id: k as u32 + 1,
            aircraft: 0,
            feasible: 1,
            cost_s: 100.0 + k as f64,
            length_m: 25_000.0 + k as f64,
        })
        .collect()
}

/// One-way latency of the graph as the stack sends it across hosts: bincode-encoded in an
/// assignment job, put by one zenoh session, received and decoded by another (TCP loopback).
fn zenoh_latency(rows: &[EdgeRow], rounds: usize) -> f64 {
    let (a, b) = net::loopback_pair(Duration::from_secs(5)).unwrap();
    let sub = b.declare_subscriber("uavmp/bench/graph").wait().unwrap();
    let publ = a.declare_publisher("uavmp/bench/graph").wait().unwrap();
    let job = AssignJob {
        mission_id: "bench".into(),
        attempt: 1,
        nonce: 1,
        mission_json: String::new(),
        time_limit_s: 1.0,
        seed: 1,
        inline: Some(rows.to_vec()),
        flown: Vec::new(),
    };
    let mut samples = Vec::new();
    // warm-up until the subscription is known, then measured rounds
    let mut warm = 0;
    while warm < 5 {
        publ.put(encode(&job).unwrap()).wait().unwrap();
        if sub
            .recv_timeout(Duration::from_millis(500))
            .unwrap()
            .is_some()
        {
            warm += 1;
        }
    }
    for _ in 0..rounds {
        let t0 = Instant::now();
        publ.put(encode(&job).unwrap()).wait().unwrap();
        let s = sub
            .recv_timeout(Duration::from_secs(10))
            .unwrap()
            .expect("a sample");
        let got: AssignJob = decode(&s.payload().to_bytes()).unwrap();
        assert_eq!(got.inline.map(|r| r.len()), Some(rows.len()));
        samples.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    median(samples)
}

/// One-way latency of the graph through the stack's same-host carrier: the edge-cost side
/// loans a slice on the assigner's iceoryx2 service and writes the rows in place, the
/// assigner side reads them in place (both ends in this process, separate nodes).
fn iceoryx2_latency(rows: &[EdgeRow], rounds: usize) -> f64 {
    let name = format!("bench-{}", std::process::id());
    let sub = GraphSubscriber::create(&name).unwrap();
    let mut publ = GraphPublisher::create(&format!("{name}-ec")).unwrap();
    let mut samples = Vec::new();
    for round in 0..rounds + 5 {
        let t0 = Instant::now();
        let header = GraphHeader {
            mission_hash: 1,
            nonce: round as u64,
            edges: 0,
        };
        publ.send(&name, header, rows).unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        let sum = loop {
            if let Some(s) = sub
                .with_graph(1, round as u64, |r| r.iter().map(|e| e.cost_s).sum::<f64>())
                .unwrap()
            {
                break s;
            }
            assert!(Instant::now() < deadline, "no iceoryx2 sample");
        };
        assert!(sum > 0.0);
        if round >= 5 {
            samples.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    median(samples)
}

fn main() {
    let quick = std::env::args().skip(1).any(|a| a == "--quick");
    let mission = if quick {
        tiny_mission()
    } else {
        repo_root().join("missions/paper-3uav-5tgt.json")
    };
    println!("mission: {}", mission.display());
    println!("| workers | wall time (s) | legs | legs/s |");
    println!("| ---: | ---: | ---: | ---: |");
    for workers in [1, 2] {
        let (wall, legs) = mission_e2e(&mission, workers);
        println!(
            "| {workers} | {wall:.1} | {legs} | {:.3} |",
            legs as f64 / wall
        );
    }
    let rows = big_graph();
    let mb = std::mem::size_of_val(rows.as_slice()) as f64 / (1 << 20) as f64;
    let ms = zenoh_latency(&rows, 50);
    println!(
        "\n{mb:.2} MB graph ({} edge rows), zenoh TCP loopback (encode, put, receive, decode), median of 50: {ms:.2} ms",
        rows.len()
    );
    let ms = iceoryx2_latency(&rows, 50);
    println!(
        "{mb:.2} MB graph, iceoryx2 (loan on the assigner's service, write in place, send, read in place), median of 50: {ms:.3} ms"
    );
}
