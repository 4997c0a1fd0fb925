//! Both turn directions, side by side in one run (docs/results.md "Both turn directions"):
//! for every random-study leg (seed 1, `N` per class, default 40) whose CBC path has an
//! obtuse end arc, GPM from CI is solved (a) from the CBC path and (b) from the path whose
//! obtuse end arcs turn the other way, one leg at a time. Prints per class: legs with such
//! a path, how often each start converged, how often (b) reached a t_f lower by > 0.1 s, and
//! the median solve time of each.
//! `cargo run --release -p uavmp-experiments --example turns_ab [N]`
use std::time::Instant;
use uavmp_gpm::{LegOptions, solve_leg};
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_paths::{cbc::plan_other_turns, plan};
use uavmp_pipeline::legs::to_gpm_guess;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(40, |s| s.parse().expect("N: a count"));
    let ac = Aircraft::default();
    let opts = LegOptions::default();
    println!("class legs with_other conv_a conv_b b_lower b_higher median_ms_a median_ms_b");
    for c in LegClass::ALL {
        let (mut with, mut conv_a, mut conv_b, mut lower, mut higher) = (0, 0, 0, 0, 0);
        let (mut ms_a, mut ms_b) = (vec![], vec![]);
        let legs = random_legs(c, n, 1, &ac);
        for l in &legs {
            let (from, to, obs) = (&l.from, &l.to, &l.obstacles);
            let Ok(primary) = plan(from, to, obs, &ac) else {
                continue;
            };
            let Some(other) = plan_other_turns(from, to, obs, &ac, &primary) else {
                continue;
            };
            let (Ok(ga), Ok(gb)) = (
                build(GuessKind::Ci, from, to, obs, &ac, Some(&primary)),
                build(GuessKind::Ci, from, to, obs, &ac, Some(&other)),
            ) else {
                continue;
            };
            with += 1;
            let timed = |g| {
                let t0 = Instant::now();
                let s = solve_leg(&ac, from, to, obs, &to_gpm_guess(g), &opts);
                (s, t0.elapsed().as_secs_f64() * 1e3)
            };
            let (a, ta) = timed(&ga);
            let (b, tb) = timed(&gb);
            ms_a.push(ta);
            ms_b.push(tb);
            conv_a += a.is_converged() as usize;
            conv_b += b.is_converged() as usize;
            if a.is_converged() && b.is_converged() {
                lower += (b.gpm.t_f < a.gpm.t_f - 0.1) as usize;
                higher += (b.gpm.t_f > a.gpm.t_f + 0.1) as usize;
            }
        }
        println!(
            "{} {} {with} {conv_a} {conv_b} {lower} {higher} {:.0} {:.0}",
            c.name(),
            legs.len(),
            median(ms_a),
            median(ms_b)
        );
    }
}
