//! Peer benchmark (docs/benchmarks.md "Peer: CasADi + FATROP / IPOPT"): our stage-3 leg
//! solver against CasADi on the same legs, side by side in one run.
//!
//! `cargo bench -p uavmp-experiments --bench peer -- [--legs article|random|all|hard]
//! [--random-per-class K] [--hard-per-kind K] [--guess si|ci] [--seed S] [--n 100]
//! [--rk4-steps 1] [--constr-tol TOL] [--repeat 1] [--out CSV]`
//!
//! Default: the article's 8 legs and 5 random legs per class of the article's six (seed 1,
//! `uavmp_paths::classes::random_legs`); `--legs hard`: the three hand-made hard legs of
//! `uavmp_gpm::hand_made_hard_legs` and K seeded legs per kind of `uavmp_paths::hard` (default 4).
//! Each leg is solved by ours
//! (`uavmp_gpm::solve_leg_si`, default `LegOptions`, from the straight-line guess SI), then
//! by shared/experiments/peer/casadi_legs.py in a venv under the target directory
//! (`target/tmp/peer-venv`, CasADi pinned to `CASADI_VERSION` from PyPI): the same problem by
//! direct multiple shooting (N intervals, RK4, piecewise-constant controls) with FATROP and
//! IPOPT on generated C code and IPOPT on CasADi's own evaluation. Both sides start from the
//! same straight-line guess and from both turn directions when the course change exceeds
//! 135° (keeping the better; the times add up): the CasADi side solves both in full, ours
//! both on its coarse mesh and the better on the real mesh (`solve_leg_si`, decision 0028).
//! Ours solves every leg once first (its result; with `--guess ci` also the guess CasADi starts
//! from), then casadi_legs.py serves the legs one at a time and ours is timed again right
//! before and right after CasADi's solves of each leg; its time is the mean of those two, so
//! that a drift of the machine's speed cancels in each leg's ratio as far as it is linear
//! over those few seconds. With `--repeat K` CasADi solves each leg K times, ours is timed
//! before, between and after, and each side's time is the median of its timings. The trajectory each
//! CasADi solver returns is flown by our own check (`flight_check::verify_flight`, its
//! control history held piecewise constant over the N intervals), so "flyable" means the same
//! on both sides. `--guess ci`: ours as `uavmp plan` solves a leg (from the CBC path,
//! `uavmp_pipeline::legs::solve_leg_from`), CasADi from the guess ours started from.
//! Without python3, pip or the network it prints `SKIPPED: <reason>`, exits 0.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;
use uavmp_gpm::aircraft_leg::{
    PSI, domes_near, end_course_candidates, state_vector, unwrap_course_near,
};
use uavmp_gpm::flight_check::verify_flight;
use uavmp_gpm::flown::ControlHistory;
use uavmp_gpm::{
    AircraftLeg, IntegrationSettings, LegOptions, LegSpec, OcpProblem, article_legs, solve_leg_si,
    straight_line_guess,
};
use uavmp_model::{Aircraft, Obstacle, StateRad};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::hard::{HardKind, hard_legs};
use uavmp_pipeline::legs::solve_leg_from;

mod casadi;
mod legs;
mod report;
mod venv;
use venv::{skip, target_dir};

use casadi::*;
use legs::*;
use report::*;

/// Relative t_f agreement counted in the summary.
const TF_AGREE: f64 = 0.0005;
const SOLVERS: [&str; 3] = ["fatrop_cg", "ipopt_cg", "ipopt"];

struct Args {
    legs: String,
    per_class: usize,
    /// Seeded legs per kind of `uavmp_paths::hard` with `--legs hard`.
    hard_per_kind: usize,
    /// The guess both sides start from: "si" (the straight line) or "ci" (the CBC path, as
    /// `uavmp plan` does; CasADi then gets the guess ours started from, re-planned turns
    /// included).
    guess: String,
    seed: u64,
    n: usize,
    rk4_steps: usize,
    constr_tol: Option<f64>,
    /// CasADi's solves of each leg, each between two timings of ours.
    repeat: usize,
    out: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        legs: "all".into(),
        per_class: 5,
        hard_per_kind: 4,
        guess: "si".into(),
        seed: 1,
        n: 100,
        rk4_steps: 1,
        constr_tol: None,
        repeat: 1,
        out: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        // cargo bench passes --bench to every bench binary.
        if k == "--bench" {
            continue;
        }
        let mut val = || it.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--legs" => a.legs = val()?,
            "--random-per-class" => {
                a.per_class = val()?.parse().map_err(|e| format!("{k}: {e}"))?
            }
            "--seed" => a.seed = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--hard-per-kind" => {
                a.hard_per_kind = val()?.parse().map_err(|e| format!("{k}: {e}"))?
            }
            "--guess" => a.guess = val()?,
            "--n" => a.n = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--rk4-steps" => a.rk4_steps = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--constr-tol" => a.constr_tol = Some(val()?.parse().map_err(|e| format!("{k}: {e}"))?),
            "--repeat" => a.repeat = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--out" => a.out = Some(PathBuf::from(val()?)),
            "-h" | "--help" => {
                println!(
                    "peer [--legs article|random|all|hard] [--random-per-class K] [--hard-per-kind K] [--guess si|ci] [--seed S] [--n N] [--rk4-steps M] [--constr-tol TOL] [--repeat K] [--out CSV]"
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if !["article", "random", "all", "hard"].contains(&a.legs.as_str()) {
        return Err(format!("--legs {}: article, random, all or hard", a.legs));
    }
    if !["si", "ci"].contains(&a.guess.as_str()) {
        return Err(format!("--guess {}: si or ci", a.guess));
    }
    if a.n < 2 || a.rk4_steps < 1 || a.repeat < 1 {
        return Err("--n ≥ 2, --rk4-steps ≥ 1 and --repeat ≥ 1".into());
    }
    Ok(a)
}

fn main() {
    let a = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("peer: {e}");
            std::process::exit(2);
        }
    };
    let target = target_dir();
    let work = target.join("tmp").join("peer");
    let build = work.join("build");
    if let Err(e) = std::fs::create_dir_all(&build) {
        skip(&format!("cannot create {}: {e}", build.display()));
    }
    let py = match ensure_venv(&target, &build) {
        Ok(p) => p,
        Err(e) => skip(&e),
    };
    let out_csv = a.out.clone().unwrap_or_else(|| work.join("peer.csv"));
    let run_t0 = Instant::now();
    let opts = LegOptions::default();
    let margin = opts.obstacle_margin_m;
    let mut legs = legs_of(&a);
    eprintln!(
        "peer: {} legs ({}, from {}), ours, then leg by leg ours, casadi {CASADI_VERSION} (N = {}, {} RK4 step(s)) and ours again",
        legs.len(),
        a.legs,
        a.guess.to_uppercase(),
        a.n,
        a.rk4_steps
    );

    // Ours, one leg at a time, nothing else running.
    let mut ours = Vec::new();
    let from_si = |l: &Leg| {
        solve_leg_si(
            &l.spec.aircraft,
            &l.spec.start,
            &l.spec.end,
            &l.spec.obstacles,
            &opts,
        )
    };
    // Ours on a leg, and with `--guess ci` the guess it started from (CasADi starts there).
    let solve_ours = |l: &Leg| {
        if a.guess != "ci" {
            return (from_si(l), None);
        }
        // As `uavmp plan` solves a leg.
        match solve_leg_from(
            GuessKind::Ci,
            &l.spec.start,
            &l.spec.end,
            &l.spec.obstacles,
            &l.spec.aircraft,
            None,
            &opts,
        ) {
            Ok(run) => {
                let guess = uavmp_gpm::InitialGuess {
                    t_s: run.guess.t_s.clone(),
                    states: run.guess.states.clone(),
                    controls: None,
                };
                (run.solution, Some(guess))
            }
            Err(e) => {
                eprintln!(
                    "peer: {} has no CBC path ({}); from SI instead",
                    l.name, e.reason
                );
                (from_si(l), None)
            }
        }
    };
    for l in &mut legs {
        let t0 = Instant::now();
        let (s, guess) = solve_ours(l);
        if let Some(g) = guess {
            l.starts = vec![start_of(&l.spec, g)];
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let (status, reason) = s.status();
        eprintln!(
            "peer: ours {:<22} {:>7.0} ms  t_f {:.3}  {status}",
            l.name, ms, s.gpm.t_f
        );
        ours.push(Ours {
            timings_ms: vec![ms],
            t_f: s.gpm.t_f,
            converged: s.is_converged(),
            status: status.to_string(),
            reason,
            qps: s.gpm.stats.qps,
        });
    }
    let legs_file = work.join("legs.json");
    std::fs::write(&legs_file, legs_json(&legs, &a, margin).to_string()).expect("legs.json");
    let ours_s = run_t0.elapsed().as_secs_f64();

    let results_file = work.join("results.jsonl");
    // Ours again on each leg right before and right after CasADi's solves of it: this VM's
    // speed drifts by tens of per cent within minutes (docs/benchmarks.md).
    let (rows, timings, py_s) = run_python(
        &py,
        &legs_file,
        &results_file,
        &build,
        legs.len(),
        a.repeat,
        |i| {
            let t0 = Instant::now();
            let t_f = solve_ours(&legs[i]).0.gpm.t_f;
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            if (t_f - ours[i].t_f).abs() > 1e-9 * ours[i].t_f.abs().max(1.0) {
                eprintln!(
                    "peer: ours {} gave t_f {t_f} again, {} the first time",
                    legs[i].name, ours[i].t_f
                );
            }
            ms
        },
    );
    let ours_s = ours_s + timings.iter().flatten().sum::<f64>() / 1e3;
    // The first pass only gave the results (and the guesses CasADi starts from).
    for (o, t) in ours.iter_mut().zip(timings) {
        o.timings_ms = t;
    }

    // One-off costs of the CasADi side: building each solver (code generation + cc).
    println!(
        "\nCasADi {CASADI_VERSION} one-off setup (per aircraft × number of domes; not in the solve times):"
    );
    for r in rows.iter().flatten() {
        if let Some(setup) = r["setup"].as_object() {
            for v in setup.values() {
                let d = v["domes"].as_u64().unwrap_or(0);
                let part = |k: &str| {
                    let s = &v[k];
                    if s.is_null() {
                        format!("{k} unavailable")
                    } else if s["cached"].as_bool() == Some(true) {
                        format!(
                            "{k} {:.1} s (codegen {:.1} s, compiled library reused)",
                            s["setup_s"].as_f64().unwrap_or(f64::NAN),
                            s["generate_s"].as_f64().unwrap_or(f64::NAN)
                        )
                    } else if s["compile_s"].is_number() {
                        format!(
                            "{k} {:.1} s (codegen {:.1} s, cc -O3 {:.1} s, {:.1} MB of C)",
                            s["setup_s"].as_f64().unwrap_or(f64::NAN),
                            s["generate_s"].as_f64().unwrap_or(f64::NAN),
                            s["compile_s"].as_f64().unwrap_or(f64::NAN),
                            s["c_bytes"].as_f64().unwrap_or(0.0) / 1e6
                        )
                    } else {
                        format!("{k} {:.2} s", s["setup_s"].as_f64().unwrap_or(f64::NAN))
                    }
                };
                println!(
                    "  {d} dome(s): {}; {}; {}",
                    part("fatrop_cg"),
                    part("ipopt_cg"),
                    part("ipopt")
                );
            }
        }
    }

    println!(
        "\n{:<16} {:>8} {:>9} {:>9} {:>9} {:>6} {:>9} {:>9} {:>8}  {:<17} {:<17} {:<17} {:<17}",
        "leg",
        "ours ms",
        "FATcg ms",
        "IPcg ms",
        "IP ms",
        "ratio",
        "our t_f",
        "FAT t_f",
        "dt_f %",
        "ours",
        "FATROP-cg",
        "IPOPT-cg",
        "IPOPT"
    );
    let mut csv = String::from(
        "leg,class,starts,ours_ms,ours_ms_before,ours_ms_after,ours_qps,ours_t_f,ours_status,ours_converged_flyable",
    );
    for s in SOLVERS {
        for c in [
            "ms",
            "iter",
            "hessians",
            "success",
            "status",
            "t_f",
            "nodes_ok",
            "flyable",
            "end_error_m",
        ] {
            csv += &format!(",{s}_{c}");
        }
    }
    csv += ",ratio_ours_fatrop_cg,t_f_rel_diff_pct\n";
    let mut records = Vec::new();
    let mut notes = Vec::new();
    for (i, l) in legs.iter().enumerate() {
        let o = &ours[i];
        let th: Vec<Theirs> = SOLVERS
            .iter()
            .map(|s| theirs(l, &rows[i], s, margin))
            .collect();
        let f = &th[0];
        let ratio =
            f.ms.filter(|_| f.success && o.converged)
                .map(|m| o.ms() / m);
        let diff = f
            .t_f
            .filter(|_| f.success && o.converged)
            .map(|t| 100.0 * (o.t_f - t) / t);
        let ours_label = if o.converged {
            "converged/flyable".to_string()
        } else {
            o.status.clone()
        };
        println!(
            "{:<16} {:>8.0} {:>9} {:>9} {:>9} {:>6} {:>9.3} {:>9} {:>8}  {:<17} {:<17} {:<17} {:<17}",
            l.name,
            o.ms(),
            opt(th[0].ms, 0),
            opt(th[1].ms, 0),
            opt(th[2].ms, 0),
            opt(ratio, 1),
            o.t_f,
            opt(f.t_f, 3),
            opt(diff, 3),
            ours_label,
            their_label(&th[0]),
            their_label(&th[1]),
            their_label(&th[2]),
        );
        if let Some(r) = &o.reason {
            notes.push(format!("{} ours: {r}", l.name));
        }
        for (k, t) in th.iter().enumerate() {
            if !t.success {
                notes.push(format!("{} {}: {}", l.name, SOLVERS[k], t.status));
            } else if !t.failures.is_empty() {
                notes.push(format!(
                    "{} {} (solved, not flyable): {}",
                    l.name,
                    SOLVERS[k],
                    t.failures.join("; ")
                ));
            }
        }
        csv += &format!(
            "{},{},{},{:.1},{:.1},{:.1},{},{:.6},{},{}",
            l.name,
            l.class,
            l.starts.len(),
            o.ms(),
            o.timings_ms[0],
            o.timings_ms[o.timings_ms.len() - 1],
            o.qps,
            o.t_f,
            o.status,
            o.converged
        );
        for t in &th {
            csv += &format!(
                ",{},{},{},{},{},{},{},{},{}",
                opt(t.ms, 1),
                t.iterations,
                t.hessians,
                t.success,
                t.status.replace(',', ";"),
                opt(t.t_f, 6),
                t.nodes_ok,
                t.flyable.map_or("".into(), |b| b.to_string()),
                opt(t.end_error_m, 3)
            );
        }
        csv += &format!(",{},{}\n", opt(ratio, 3), opt(diff, 4));
        records.push(Record {
            article: l.class == "paper",
            ours: o.clone(),
            theirs: th,
            ratio,
            diff,
        });
    }
    let groups: Vec<(&str, Vec<&Record>)> = [
        (
            "article legs",
            records.iter().filter(|r| r.article).collect::<Vec<_>>(),
        ),
        (
            if a.legs == "hard" {
                "hard legs"
            } else {
                "random legs"
            },
            records.iter().filter(|r| !r.article).collect(),
        ),
        ("all legs", records.iter().collect()),
    ]
    .into_iter()
    .filter(|(_, v)| !v.is_empty())
    .collect();
    // "all legs" only when it is more than one of the others.
    let groups = if groups.len() == 2 {
        &groups[..1]
    } else {
        &groups[..]
    };
    for (name, rs) in groups {
        summarize(name, rs);
    }
    if !notes.is_empty() {
        println!("\nnotes:");
        for n in &notes {
            println!("  {n}");
        }
    }
    println!(
        "\nours {:.0} s, casadi side {:.0} s (setup included), whole run {:.0} s",
        ours_s,
        py_s,
        run_t0.elapsed().as_secs_f64()
    );
    if let Some(d) = out_csv.parent() {
        let _ = std::fs::create_dir_all(d);
    }
    std::fs::write(&out_csv, csv).expect("peer CSV");
    println!("CSV: {}", out_csv.display());
}
