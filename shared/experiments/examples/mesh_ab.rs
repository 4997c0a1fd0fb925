//! Does the mesh explain Figure 12's small misses? (docs/results.md "Both turn directions")
//! The mesh follows the guess's duration, so SI and BI solve a leg on another mesh than CI.
//! For the random study's legs of the classes where CI trails at 0.1 s (seed 1, `N` per
//! class, default 40), GPM from SI and BI is solved (a) as `uavmp leg` does and (b) with at
//! least CI's interval count; printed per class: legs where each beats CI's t_f by > 0.1 s.
//! `cargo run --release -p uavmp-experiments --example mesh_ab [N]`
use rayon::prelude::*;
use uavmp_gpm::{LegOptions, solve_leg};
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_pipeline::legs::to_gpm_guess;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(40, |s| s.parse().expect("N: a count"));
    let ac = Aircraft::default();
    let opts = LegOptions::default();
    println!(
        "class legs si_beats_ci(a) si_beats_ci(b) bi_beats_ci(a) bi_beats_ci(b) ci_beats_si(a) ci_beats_si(b)"
    );
    for c in [LegClass::ALL[1], LegClass::ALL[4], LegClass::ALL[5]] {
        let rows: Vec<[i32; 6]> = random_legs(c, n, 1, &ac)
            .par_iter()
            .map(|l| {
                let solve = |kind, o: &LegOptions| {
                    let g = build(kind, &l.from, &l.to, &l.obstacles, &ac, None).ok()?;
                    let s = solve_leg(&ac, &l.from, &l.to, &l.obstacles, &to_gpm_guess(&g), o);
                    s.is_converged().then_some((s.gpm.t_f, g.duration_s()))
                };
                let mut r = [0; 6];
                let Some((ci, ci_dur)) = solve(GuessKind::Ci, &opts) else {
                    return r;
                };
                let same = LegOptions {
                    min_intervals: opts.mesh_for(ci_dur).intervals(),
                    ..opts.clone()
                };
                for (k, kind) in [GuessKind::Si, GuessKind::Bi].into_iter().enumerate() {
                    let a = solve(kind, &opts).map(|x| x.0);
                    let b = solve(kind, &same).map(|x| x.0);
                    r[2 * k] = a.is_some_and(|t| t < ci - 0.1) as i32;
                    r[2 * k + 1] = b.is_some_and(|t| t < ci - 0.1) as i32;
                    if k == 0 {
                        r[4] = a.is_some_and(|t| ci < t - 0.1) as i32;
                        r[5] = b.is_some_and(|t| ci < t - 0.1) as i32;
                    }
                }
                r
            })
            .collect();
        let s = |k: usize| rows.iter().map(|r| r[k]).sum::<i32>();
        println!(
            "{} {} {} {} {} {} {} {}",
            c.name(),
            rows.len(),
            s(0),
            s(1),
            s(2),
            s(3),
            s(4),
            s(5)
        );
    }
}
