//! Stage 2 benchmark: seeded random instances shaped like the article's study (3–7 UAVs,
//! 10–34 targets) and 20 × 200, against the exact optimum where it is known, then the
//! min-max mTSP set (TSPLIB eil51, berlin52, eil76, rat99, m = 2, 3, 5, 7) against LKH-3.
//! `cargo bench -p uavmp-assign --bench assign -- [FILTER] [--mtsp-seconds S]
//! [--reference-s S] [--tsplib-dir DIR]`: FILTER runs the cases whose name contains it;
//! `--mtsp-seconds` overrides the 10 s per mTSP case; `--reference-s 60` adds, where the
//! exact optimum is unknown, a 60 s run (another seed) to compare against.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;
use uavmp_assign::tsplib::{LKH3_LONGEST_TOUR, SALESMEN, min_max_mtsp, parse_tsplib};
use uavmp_assign::*;

const SPEED_M_S: f64 = 250.0;

/// Targets 25–45 km from their nearest neighbour (rejection sampling in a square sized to
/// their number), entries and exits on two lines 3–6 km apart, costs = distance / 250 m/s
/// times a per-UAV, per-edge factor in [1, 1.15) (turns make real flight times asymmetric).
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

/// What to run.
#[derive(clap::Parser)]
struct Args {
    /// Run the cases whose name contains this.
    filter: Option<String>,
    /// Time limit of each min-max mTSP case (s).
    #[arg(long, default_value_t = 10.0)]
    mtsp_seconds: f64,
    /// Where the exact optimum is unknown, also a run of this many seconds (another seed)
    /// to compare against.
    #[arg(long)]
    reference_s: Option<f64>,
    /// A folder of TSPLIB .tsp files (eil51, berlin52, eil76, rat99).
    #[arg(long)]
    tsplib_dir: Option<PathBuf>,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() {
    let args = <Args as clap::Parser>::parse();
    let filter = args.filter.clone();
    let wanted = |name: &str| filter.as_ref().is_none_or(|f| name.contains(f.as_str()));
    let mtsp_s = args.mtsp_seconds;
    let tsplib_dir = || args.tsplib_dir.clone().filter(|d| d.is_dir());

    println!("## Random instances shaped like the article's study (λ = 0.5, costs in s)");
    println!();
    let reference_s = args.reference_s;
    println!(
        "| case | UAVs × targets | exact F (time) | heuristic F | time | limit | work (M) | stop | gap |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut cases: Vec<(String, usize, usize, u64, f64)> = Vec::new();
    for (k, &(m, n)) in [
        (3, 10),
        (3, 12),
        (4, 12),
        (4, 14),
        (5, 14),
        (5, 16),
        (7, 16),
    ]
    .iter()
    .enumerate()
    {
        for s in 0..2u64 {
            cases.push((format!("art-{m}x{n}-{s}"), m, n, 100 * k as u64 + s, 1.0));
        }
    }
    for &(m, n) in &[(5usize, 20usize), (6, 28), (7, 34)] {
        for s in 0..2u64 {
            cases.push((format!("art-{m}x{n}-{s}"), m, n, 900 + n as u64 + s, 1.0));
        }
    }
    for s in 0..2u64 {
        cases.push((format!("large-20x200-{s}"), 20, 200, 5000 + s, 10.0));
    }
    for (name, m, n, seed, limit) in cases {
        if !wanted(&name) {
            continue;
        }
        let p = article_instance(seed, m, n, 0.5);
        let (exact, exact_txt) = if n <= 16 {
            let t = Instant::now();
            let opts = ExactOptions {
                time_limit_s: 120.0,
                ..Default::default()
            };
            match solve_exact(&p, &opts) {
                Ok(s) => (
                    Some(s.objective),
                    format!("{:.2} ({:.2} s)", s.objective, t.elapsed().as_secs_f64()),
                ),
                Err(e) => (None, format!("— ({e})")),
            }
        } else {
            (None, "—".to_string())
        };
        let ho = HeuristicOptions {
            time_limit_s: limit,
            seed: 1,
            ..Default::default()
        };
        let t = Instant::now();
        let h = solve_heuristic(&p, &ho);
        let secs = t.elapsed().as_secs_f64();
        let f = p.evaluate(&h.assignment).expect("feasible").objective;
        let gap = match (exact, reference_s) {
            (Some(e), _) => format!("{:+.3} % to exact", 100.0 * (f - e) / e),
            (None, Some(r)) => {
                let ro = HeuristicOptions {
                    time_limit_s: r,
                    seed: 2,
                    ..Default::default()
                };
                let rh = solve_heuristic(&p, &ro);
                let rf = p.evaluate(&rh.assignment).expect("feasible").objective;
                format!("{:+.3} % to {r} s run ({rf:.2})", 100.0 * (f - rf) / rf)
            }
            (None, None) => "unknown".into(),
        };
        println!(
            "| {name} | {m} × {n} | {exact_txt} | {f:.2} | {secs:.2} s | {limit} s | {:.0} | {:?} | {gap} |",
            h.work as f64 / 1e6,
            h.stop
        );
    }

    println!();
    println!(
        "## Min-max mTSP (TSPLIB, depot = node 1, exact Euclidean, longest tour), {mtsp_s} s each"
    );
    println!();
    let Some(dir) = tsplib_dir() else {
        println!(
            "TSPLIB files not found (pass --tsplib-dir, a folder of TSPLIB .tsp files): skipped"
        );
        return;
    };
    println!("| instance | m | ours (longest tour) | LKH-3 | gap | time | work (M) | stop |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut worst: f64 = f64::NEG_INFINITY;
    for (name, refs) in LKH3_LONGEST_TOUR {
        let path = dir.join(format!("{name}.tsp"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            println!(
                "| {name} | — | {} missing: skipped | | | | |",
                path.display()
            );
            continue;
        };
        let tsp = parse_tsplib(&text).expect("valid TSPLIB");
        for (k, &m) in SALESMEN.iter().enumerate() {
            let case = format!("mtsp-{name}-m{m}");
            if !wanted(&case) {
                continue;
            }
            let (p, _) = min_max_mtsp(&tsp, m).expect("valid");
            let ho = HeuristicOptions {
                time_limit_s: mtsp_s,
                seed: 1,
                ..Default::default()
            };
            let t = Instant::now();
            let h = solve_heuristic(&p, &ho);
            let secs = t.elapsed().as_secs_f64();
            let ev = p.evaluate(&h.assignment).expect("feasible");
            let gap = 100.0 * (ev.max - refs[k]) / refs[k];
            worst = worst.max(gap);
            println!(
                "| {name} | {m} | {:.2} | {:.2} | {gap:+.2} % | {secs:.1} s | {:.0} | {:?} |",
                ev.max,
                refs[k],
                h.work as f64 / 1e6,
                h.stop
            );
        }
    }
    if worst.is_finite() {
        println!();
        println!("worst gap to LKH-3: {worst:+.2} %");
    }
}
