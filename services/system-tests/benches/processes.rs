//! Benchmark of the planner processes (`cargo bench -p uavmp-system-tests`): end-to-end
//! wall time of the article's mission through the zenoh front door with 1 and 2 workers,
//! legs per second, and the latency of a 1 MB graph-sized payload through zenoh on
//! loopback. Prints a table for docs/benchmarks.md; asserts nothing about speed.
//! `UAVMP_BENCH_QUICK=1` uses the 2-UAV test mission instead of the article's.

use std::time::{Duration, Instant};
use uavmp_bus::net;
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

/// One-way latency of `bytes` from a publisher session to a subscriber session.
fn zenoh_latency(bytes: usize, rounds: usize) -> f64 {
    let (a, b) = net::loopback_pair(Duration::from_secs(5)).unwrap();
    let sub = b.declare_subscriber("uavmp/bench/graph").wait().unwrap();
    let publ = a.declare_publisher("uavmp/bench/graph").wait().unwrap();
    let payload = vec![7u8; bytes];
    let mut samples = Vec::new();
    // warm-up until the subscription is known, then measured rounds
    let mut warm = 0;
    while warm < 5 {
        publ.put(payload.clone()).wait().unwrap();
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
        publ.put(payload.clone()).wait().unwrap();
        let s = sub
            .recv_timeout(Duration::from_secs(10))
            .unwrap()
            .expect("a sample");
        assert_eq!(s.payload().len(), bytes);
        samples.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    median(samples)
}

/// One-way latency of `bytes` through an iceoryx2 slice sample: loan, write in place, send,
/// receive and read in place (publisher and subscriber in this process, separate nodes).
fn iceoryx2_latency(bytes: usize, rounds: usize) -> f64 {
    use iceoryx2::prelude::*;
    set_log_level(LogLevel::Error);
    let name = ServiceName::new(&format!("uavmp/bench/graph-{}", std::process::id())).unwrap();
    let pn = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let sn = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let ps = pn
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .open_or_create()
        .unwrap();
    let ss = sn
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .open_or_create()
        .unwrap();
    let publ = ps
        .publisher_builder()
        .initial_max_slice_len(bytes)
        .create()
        .unwrap();
    let sub = ss.subscriber_builder().create().unwrap();
    let payload = vec![7u8; bytes];
    let mut samples = Vec::new();
    for round in 0..rounds + 5 {
        let t0 = Instant::now();
        let s = publ.loan_slice_uninit(bytes).unwrap();
        let s = s.write_from_slice(&payload);
        s.send().unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        let got = loop {
            if let Some(x) = sub.receive().unwrap() {
                break x;
            }
            assert!(Instant::now() < deadline, "no iceoryx2 sample");
        };
        let p: &[u8] = got.payload();
        assert!(p.len() == bytes && p[bytes - 1] == 7);
        if round >= 5 {
            samples.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    median(samples)
}

fn main() {
    let quick = std::env::var_os("UAVMP_BENCH_QUICK").is_some();
    let mission = if quick {
        repo_root().join("services/system-tests/data/tiny-2uav-2tgt.json")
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
    let ms = zenoh_latency(1 << 20, 50);
    println!("\n1 MB payload, zenoh TCP loopback (client → peer), median of 50: {ms:.2} ms");
    let ms = iceoryx2_latency(1 << 20, 50);
    println!(
        "1 MB payload, iceoryx2 slice sample (loan, write in place, send, read in place), median of 50: {ms:.3} ms"
    );
}
