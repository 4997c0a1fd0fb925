// Temporary experiment driver (not committed).
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavmp_assign::tsplib::{min_max_mtsp, parse_tsplib};
use uavmp_assign::*;
const SPEED_M_S: f64 = 250.0;
fn article_instance(seed: u64, m: usize, n: usize, lambda: f64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = 35_000.0 * (n as f64).sqrt() + 20_000.0;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut tries = 0;
    while pts.len() < n {
        tries += 1;
        let p = (rng.random_range(0.0..side), rng.random_range(0.0..side));
        let nearest = pts
            .iter()
            .map(|q| (p.0 - q.0).hypot(p.1 - q.1))
            .fold(f64::INFINITY, f64::min);
        let ok = pts.is_empty() || (25_000.0..=45_000.0).contains(&nearest) || tries > 100_000;
        if ok {
            pts.push(p);
        }
    }
    let mut line = |x0: f64| {
        let mut y = side / 2.0 - 4_500.0 * m as f64 / 2.0;
        (0..m)
            .map(|_| {
                y += rng.random_range(3_000.0..6_000.0);
                (x0, y)
            })
            .collect::<Vec<_>>()
    };
    let entries = line(-20_000.0);
    let exits = line(side + 20_000.0);
    let uavs: Vec<UavCosts> = (0..m)
        .map(|u| {
            let mut t = |a: (f64, f64), b: (f64, f64)| {
                Some((a.0 - b.0).hypot(a.1 - b.1) / SPEED_M_S * rng.random_range(1.0..1.15))
            };
            UavCosts {
                entry_to_target: pts.iter().map(|&p| t(entries[u], p)).collect(),
                target_to_exit: pts.iter().map(|&p| t(p, exits[u])).collect(),
                entry_to_exit: t(entries[u], exits[u]),
                target_to_target: pts
                    .iter()
                    .map(|&a| pts.iter().map(|&b| t(a, b)).collect())
                    .collect(),
            }
        })
        .collect();
    Problem::new(lambda, n, &uavs).expect("valid")
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args[1].as_str();
    let secs: f64 = args[2].parse().unwrap();
    let seeds: Vec<u64> = args[3].split(',').map(|s| s.parse().unwrap()).collect();
    let p = if what == "large" {
        article_instance(5000, 20, 200, 0.5)
    } else {
        let (name, m) = what.split_once(':').unwrap();
        let text = std::fs::read_to_string(format!("/work/shared/data/tsplib/{name}.tsp")).unwrap();
        min_max_mtsp(&parse_tsplib(&text).unwrap(), m.parse().unwrap())
            .unwrap()
            .0
    };
    for s in seeds {
        let t = std::time::Instant::now();
        let h = solve_heuristic(
            &p,
            &HeuristicOptions {
                seed: s,
                time_limit_s: secs,
                big_ruin_share: std::env::var("BR")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(0.3),
                starts: std::env::var("ST").map(|v| v.parse().unwrap()).unwrap_or(4),
                mean_removed: std::env::var("MR")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(10.0),
                tie_break: std::env::var("TB")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(1e-2),
                t_start: std::env::var("T0")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(0.5),
                t_end: std::env::var("T1")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(0.005),
                ..Default::default()
            },
        );
        let ev = p.evaluate(&h.assignment).unwrap();
        println!(
            "{what} seed {s}: F {:.2} max {:.2} sum {:.2} it {} {:.1}s {:?}",
            ev.objective,
            ev.max,
            ev.sum,
            h.iterations,
            t.elapsed().as_secs_f64(),
            h.stop
        );
    }
}
