//! Stage-1 benchmark (`cargo bench -p uavmp-paths`): time per obstacle-free 3D edge, per
//! obstacle-avoiding edge, per whole mission graph (the article's and a seeded random
//! 7 × 34), and our 2D Dubins core against the `dubins_paths` crate on the same poses.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use std::hint::black_box;
use std::time::Instant;
use uavmp_model::random::{RandomMissionSpec, random_mission};
use uavmp_model::{Aircraft, Obstacle, PAPER_MISSION_JSON, StateRad, parse_mission};
use uavmp_paths::geom::Pose2;
use uavmp_paths::{dubins, mission_graph, plan};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn random_pair(rng: &mut ChaCha8Rng) -> (StateRad, StateRad) {
    let d = rng.random_range(25e3..45e3);
    let b: f64 = rng.random_range(-PI..PI);
    let mk = |x, y, rng: &mut ChaCha8Rng| StateRad {
        x,
        y,
        h: rng.random_range(3500.0..4500.0),
        v: 250.0,
        course: rng.random_range(-PI..PI),
        pitch: 0.0,
        roll: 0.0,
    };
    let a = mk(0.0, 0.0, rng);
    let c = mk(d * b.sin(), d * b.cos(), rng);
    (a, c)
}

/// Median of per-item times (µs) over `batches` batches of `per_batch` calls.
fn time_batches(batches: usize, per_batch: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut t = Vec::with_capacity(batches);
    for b in 0..batches {
        let t0 = Instant::now();
        for i in 0..per_batch {
            f(b * per_batch + i);
        }
        t.push(t0.elapsed().as_secs_f64() * 1e6 / per_batch as f64);
    }
    median(t)
}

fn main() {
    let ac = Aircraft::default();
    let threads = rayon::current_num_threads();
    println!("stage-1 benchmark ({threads} rayon threads; single edges on one thread)");

    // Obstacle-free 3D edges.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pairs: Vec<_> = (0..10_000).map(|_| random_pair(&mut rng)).collect();
    let free_us = time_batches(50, 200, |i| {
        let (a, b) = &pairs[i % pairs.len()];
        black_box(plan(a, b, &[], &ac).unwrap());
    });
    println!("obstacle-free 3D edge:      median {free_us:8.3} µs per edge   (target ≤ 2 µs)");

    // Obstacle-avoiding edges: a dome of 4.5–6 km across the middle of each chord.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut times = Vec::new();
    let mut infeasible = 0;
    for _ in 0..300 {
        let (a, b) = random_pair(&mut rng);
        let off = rng.random_range(-2000.0..2000.0);
        let d = (b.x.hypot(b.y)).max(1.0);
        let o = Obstacle {
            x_m: 0.5 * b.x + off * b.y / d,
            y_m: 0.5 * b.y - off * b.x / d,
            z_m: 0.0,
            radius_m: rng.random_range(4500.0..6000.0),
        };
        let t0 = Instant::now();
        match plan(&a, &b, &[o], &ac) {
            Ok(p) if p.avoids_obstacles => times.push(t0.elapsed().as_secs_f64() * 1e3),
            Ok(_) => {}
            Err(_) => infeasible += 1,
        }
    }
    let n_avoid = times.len();
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    println!(
        "obstacle-avoiding edge:     median {:8.3} ms per edge, p90 {:.3} ms, max {:.3} ms ({n_avoid} of 300 avoided, {infeasible} infeasible)   (target ≤ 10 ms)",
        median(times),
        sorted[sorted.len() * 9 / 10],
        sorted[sorted.len() - 1]
    );

    // Whole graphs.
    let paper = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
    let spec = RandomMissionSpec {
        uavs: 7,
        targets: 34,
        obstacles: 20,
        seed: 7,
    };
    let random = random_mission(&spec);
    for (m, runs) in [(&paper, 20), (&random, 5)] {
        let mut t = Vec::new();
        let mut last = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            last = mission_graph(m);
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        let avoid = last
            .iter()
            .filter(|e| e.result.as_ref().is_ok_and(|p| p.avoids_obstacles))
            .count();
        let bad = last.iter().filter(|e| e.result.is_err()).count();
        println!(
            "graph {:32} {:5} edges ({avoid} avoid obstacles, {bad} infeasible, {} obstacles): median {:8.1} ms",
            m.name,
            last.len(),
            m.obstacles.len(),
            median(t)
        );
    }
    println!("  (target: 7 × 34 graph ≤ 1000 ms)");

    // 2D Dubins core against dubins_paths on the same poses.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let poses: Vec<(Pose2, Pose2)> = (0..10_000)
        .map(|_| {
            let span = 40_000.0;
            let p = |rng: &mut ChaCha8Rng| {
                Pose2::new(
                    rng.random_range(-span..span),
                    rng.random_range(-span..span),
                    rng.random_range(-PI..PI),
                )
            };
            (p(&mut rng), p(&mut rng))
        })
        .collect();
    let r = ac.r_h_m;
    let mut worst = 0.0f64;
    for (a, b) in &poses {
        let ours = dubins::shortest(a, b, r).length();
        let theirs = reference(a, b, r);
        worst = worst.max((ours - theirs).abs() / theirs.max(1.0));
    }
    let ours_us = time_batches(50, 1000, |i| {
        let (a, b) = &poses[i % poses.len()];
        black_box(dubins::shortest(black_box(a), black_box(b), r).length());
    });
    let theirs_us = time_batches(50, 1000, |i| {
        let (a, b) = &poses[i % poses.len()];
        black_box(reference(black_box(a), black_box(b), r));
    });
    println!(
        "2D Dubins shortest path:    ours {:.3} µs, dubins_paths {:.3} µs per path; largest relative length difference {worst:.2e}",
        ours_us, theirs_us
    );
}

fn reference(a: &Pose2, b: &Pose2, r: f64) -> f64 {
    use dubins_paths::f64::{DubinsPath, PosRot};
    let q0 = PosRot::from_floats(a.x, a.y, FRAC_PI_2 - a.course);
    let q1 = PosRot::from_floats(b.x, b.y, FRAC_PI_2 - b.course);
    DubinsPath::shortest_from(q0, q1, r).unwrap().length()
}
