//! Both turn directions, side by side in one run (docs/results.md "Both turn directions"):
//! for every random-study leg (seed 1, `N` per class, default 40) whose CBC path has an
//! obtuse end arc, GPM from CI is solved (a) from the CBC path alone and (b) from it and the
//! path turning the other way (`gpm::solve_leg_from_best`, as `uavmp plan` does), legs in the
//! same order, one at a time. Prints per class: legs with the other path, how often it was
//! continued, t_f of (b) against (a), median solve time of each.
//! `cargo run --release -p uavmp-experiments --example turns_ab [N]`
use std::time::Instant;
use uavmp_gpm::{InitialGuess, LegOptions, solve_leg_from_best};
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_paths::{cbc::plan_other_turns, plan};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(40, |s| s.parse().expect("N: a count"));
    let ac = Aircraft::default();
    let opts = LegOptions::default();
    let to_gpm = |g: &uavmp_paths::guess::TimedGuess| InitialGuess {
        t_s: g.t_s.clone(),
        states: g.states.clone(),
        controls: None,
    };
    println!(
        "class legs with_other other_won better>0.1s worse>0.1s conv_a conv_b median_ms_a median_ms_b median_ms_a_all median_ms_b_all"
    );
    for c in LegClass::ALL {
        let (mut with, mut won, mut better, mut worse, mut conv_a, mut conv_b) = (0, 0, 0, 0, 0, 0);
        let (mut ms_a, mut ms_b, mut all_a, mut all_b) = (vec![], vec![], vec![], vec![]);
        for l in random_legs(c, n, 1, &ac) {
            let Ok(primary) = plan(&l.from, &l.to, &l.obstacles, &ac) else {
                continue;
            };
            let Ok(g) = build(
                GuessKind::Ci,
                &l.from,
                &l.to,
                &l.obstacles,
                &ac,
                Some(&primary),
            ) else {
                continue;
            };
            let other =
                plan_other_turns(&l.from, &l.to, &l.obstacles, &ac, &primary).and_then(|p| {
                    build(GuessKind::Ci, &l.from, &l.to, &l.obstacles, &ac, Some(&p)).ok()
                });
            let t0 = Instant::now();
            let a = solve_leg_from_best(&ac, &l.from, &l.to, &l.obstacles, &[to_gpm(&g)], &opts);
            let ta = t0.elapsed().as_secs_f64() * 1e3;
            all_a.push(ta);
            conv_a += a.is_converged() as usize;
            let Some(o) = other else {
                all_b.push(ta);
                conv_b += a.is_converged() as usize;
                continue;
            };
            with += 1;
            let t1 = Instant::now();
            let b = solve_leg_from_best(
                &ac,
                &l.from,
                &l.to,
                &l.obstacles,
                &[to_gpm(&g), to_gpm(&o)],
                &opts,
            );
            let tb = t1.elapsed().as_secs_f64() * 1e3;
            all_b.push(tb);
            ms_a.push(ta);
            ms_b.push(tb);
            conv_b += b.is_converged() as usize;
            won += (b.start_guess == 1) as usize;
            if a.is_converged() && b.is_converged() {
                let d = b.gpm.t_f - a.gpm.t_f;
                better += (d < -0.1) as usize;
                worse += (d > 0.1) as usize;
            }
        }
        println!(
            "{} {} {with} {won} {better} {worse} {conv_a} {conv_b} {:.0} {:.0} {:.0} {:.0}",
            c.name(),
            all_a.len(),
            median(ms_a),
            median(ms_b),
            median(all_a),
            median(all_b)
        );
    }
}
