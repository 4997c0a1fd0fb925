//! The cost models against flown t_f (docs/results.md "Cost models"): for every converged CI
//! sample of the random study (docs/results/random-flown) and the hard-leg study
//! (docs/results/hard), the article's estimate / t_f and the flight-time model's, per class.
//! `cargo run --release -p uavmp-experiments --example cost_fit`
use std::path::Path;
use uavmp_experiments::random::{numbered, read_samples};
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::flight_time::flight_time;
use uavmp_paths::hard::{HardKind, hard_legs};

fn main() {
    let ac = Aircraft::default();
    // Numbered as the two studies number them (class × per-class count + k).
    let random = numbered(LegClass::ALL.map(|c| random_legs(c, 200, 1, &ac)), 200);
    let hard = numbered(HardKind::ALL.map(|k| hard_legs(k, 100, 1, &ac)), 100);
    let legs = random
        .into_iter()
        .map(|(id, l)| (id, l, "random"))
        .chain(hard.into_iter().map(|(id, l)| (id, l, "hard")));
    let rs = read_samples(Path::new("docs/results/random-flown/samples.csv")).unwrap();
    let hs = read_samples(Path::new("docs/results/hard/samples.csv")).unwrap();
    let mut rows = Vec::new();
    let t0 = std::time::Instant::now();
    for (id, leg, study) in legs {
        let (from, to, obs) = (&leg.from, &leg.to, &leg.obstacles);
        let set = if study == "random" { &rs } else { &hs };
        let Some(s) = set.iter().find(|s| s.leg == id && s.converged()) else {
            continue;
        };
        let Ok(p) = uavmp_paths::plan(from, to, obs, &ac) else {
            continue;
        };
        let art = p.length_m() / (0.5 * (from.v + to.v));
        let ft = flight_time(from, to, obs, &ac).unwrap();
        rows.push((
            leg.class.clone(),
            art / s.t_f_s,
            ft.time_s / s.t_f_s,
            ft.turn_radius_m,
            s.t_f_s,
        ));
    }
    eprintln!(
        "{} legs in {:.1} ms",
        rows.len(),
        t0.elapsed().as_secs_f64() * 1e3
    );
    let mut classes: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    classes.dedup();
    classes.push("ALL".into());
    for c in classes {
        let sel: Vec<_> = rows.iter().filter(|r| c == "ALL" || r.0 == c).collect();
        let q = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            let n = v.len();
            let within = v.iter().filter(|x| (**x - 1.0).abs() <= 0.05).count() as f64 / n as f64;
            format!(
                "p5 {:.3} p50 {:.3} p95 {:.3} within5% {:.1}%",
                v[n / 20],
                v[n / 2],
                v[n * 19 / 20],
                within * 100.0
            )
        };
        println!(
            "{c:5} n={:4} article: {}   flight: {}",
            sel.len(),
            q(sel.iter().map(|r| r.1).collect()),
            q(sel.iter().map(|r| r.2).collect())
        );
    }
}
