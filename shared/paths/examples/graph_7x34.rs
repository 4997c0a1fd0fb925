//! Plans the seeded random 7 × 34 mission's graph once (for profiling: run it under
//! `perf stat -e instructions` or callgrind with RAYON_NUM_THREADS=1).
use uavmp_model::random::{RandomMissionSpec, random_mission};
fn main() {
    let m = random_mission(&RandomMissionSpec {
        uavs: 7,
        targets: 34,
        obstacles: 20,
        seed: 7,
    });
    let t0 = std::time::Instant::now();
    let g = uavmp_paths::mission_graph(&m);
    let avoid = g
        .iter()
        .filter(|e| e.result.as_ref().is_ok_and(|p| p.avoids_obstacles))
        .count();
    let total: f64 = g.iter().filter_map(|e| e.cost_s()).sum();
    println!(
        "{} edges, {avoid} avoid, Σ cost {total:.3} s, {:.0} ms",
        g.len(),
        t0.elapsed().as_secs_f64() * 1e3
    );
}
