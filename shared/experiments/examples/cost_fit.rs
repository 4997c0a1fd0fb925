//! The cost models against flown t_f (docs/results.md "Cost models"): for every converged CI
//! sample of the random study (docs/results/random-flown) and the hard-leg study
//! (docs/results/hard), the article's estimate / t_f, the flight-time model's and the
//! calibrated one's, per class.
//! `cargo run --release -p uavmp-experiments --example cost_fit [-- --fit] [-- --check
//! SAMPLES.csv SEED PER_CLASS]`: `--fit` fits the calibrated model's weights
//! (`uavmp_paths::calibrated::WEIGHTS`) on the random study's legs, with the figures of a fit
//! on one half tested on the other; `--check` measures the three models on the random legs
//! of another run of `uavmp experiment random` instead (another seed: legs no fit has seen).
use std::path::Path;
use uavmp_experiments::random::{numbered, read_samples};
use uavmp_model::Aircraft;
use uavmp_paths::calibrated::{WEIGHTS, calibrate, features};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::flight_time::flight_time;
use uavmp_paths::hard::{HardKind, hard_legs};

/// Least squares of ln(t_f / estimate) on the features: w.
fn fit(rows: &[([f64; 6], f64)]) -> [f64; 6] {
    let a = nalgebra::DMatrix::from_fn(rows.len(), 6, |i, j| rows[i].0[j]);
    let b = nalgebra::DVector::from_fn(rows.len(), |i, _| rows[i].1);
    let w = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .expect("a least-squares solution");
    std::array::from_fn(|j| w[j])
}

fn within_5(rows: &[([f64; 6], f64)], w: &[f64; 6]) -> f64 {
    let n = rows
        .iter()
        .filter(|(f, y)| {
            let c: f64 = f.iter().zip(w).map(|(f, w)| f * w).sum();
            ((c - y).exp().recip() - 1.0).abs() <= 0.05
        })
        .count();
    n as f64 / rows.len() as f64
}

fn main() {
    let ac = Aircraft::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let check = args.iter().position(|a| a == "--check").map(|k| {
        (
            args[k + 1].clone(),
            args[k + 2].parse::<u64>().expect("SEED"),
            args[k + 3].parse::<usize>().expect("PER_CLASS"),
        )
    });
    let (random_csv, seed, per_class) =
        check
            .clone()
            .unwrap_or(("docs/results/random-flown/samples.csv".into(), 1, 200));
    // Numbered as the two studies number them (class × per-class count + k).
    let random = numbered(
        LegClass::ALL.map(|c| random_legs(c, per_class, seed, &ac)),
        per_class,
    );
    let hard = if check.is_some() {
        Vec::new()
    } else {
        numbered(HardKind::ALL.map(|k| hard_legs(k, 100, 1, &ac)), 100)
    };
    let legs = random
        .into_iter()
        .map(|(id, l)| (id, l, "random"))
        .chain(hard.into_iter().map(|(id, l)| (id, l, "hard")));
    let rs = read_samples(Path::new(&random_csv)).unwrap();
    let hs = read_samples(Path::new("docs/results/hard/samples.csv")).unwrap();
    let mut fit_rows: Vec<([f64; 6], f64)> = Vec::new();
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
        let cal = calibrate(ft.time_s, from, to, p.length_m());
        if study == "random"
            && let Some(f) = features(from, to, p.length_m())
        {
            fit_rows.push((f, (s.t_f_s / ft.time_s).ln()));
        }
        rows.push((
            leg.class.clone(),
            art / s.t_f_s,
            ft.time_s / s.t_f_s,
            cal / s.t_f_s,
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
            "{c:5} n={:4} article: {}   flight: {}   calibrated: {}",
            sel.len(),
            q(sel.iter().map(|r| r.1).collect()),
            q(sel.iter().map(|r| r.2).collect()),
            q(sel.iter().map(|r| r.3).collect())
        );
    }
    if args.iter().any(|a| a == "--fit") {
        let w = fit(&fit_rows);
        println!("w over {} legs: {w:?}", fit_rows.len());
        println!("in the code:    {WEIGHTS:?}");
        // Even-numbered legs fit, odd-numbered test, and the other way round.
        let (even, odd): (Vec<_>, Vec<_>) =
            fit_rows.iter().enumerate().partition(|(i, _)| i % 2 == 0);
        let even: Vec<_> = even.into_iter().map(|(_, r)| *r).collect();
        let odd: Vec<_> = odd.into_iter().map(|(_, r)| *r).collect();
        println!(
            "fit on the even legs, within ±5 % on the odd: {:.1} %; the other way round: {:.1} %",
            100.0 * within_5(&odd, &fit(&even)),
            100.0 * within_5(&even, &fit(&odd))
        );
    }
}
