//! Stage-3 benchmark by initial guess (`cargo bench -p uavmp-pipeline`): the article's legs
//! and seeded random legs of the six scenario classes, each solved by GPM from SI, BI, VI,
//! CI and CR. Prints per-leg solve time and QPs, convergence rates, the share of legs on
//! which each guess reaches the best optimum found (the article's Figure 12) and the ratio
//! of each guess's path length to the optimised trajectory's (Figure 11).
//! Knobs are arguments: `cargo bench -p uavmp-pipeline --bench guesses -- --per-class 5
//! --only random --kinds ci,cr --csv out.csv` (`-- --help` lists them all).

use std::collections::BTreeMap;
use uavmp_gpm::LegOptions;
use uavmp_model::{PAPER_MISSION_JSON, parse_mission};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, assign};
use uavmp_pipeline::legs::solve_leg_from;
use uavmp_pipeline::plan::legs_of;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct Row {
    class: String,
    kind: GuessKind,
    converged: bool,
    t_f: f64,
    qps: usize,
    ms: f64,
    err_m: f64,
    ratio: f64,
}

/// What to run; the defaults are the bench's standard run.
#[derive(clap::Parser)]
struct Args {
    /// Random legs per class.
    #[arg(long, default_value_t = 5)]
    per_class: usize,
    /// One part only: paper or random.
    #[arg(long, value_parser = ["paper", "random"])]
    only: Option<String>,
    /// Guesses to run (si, bi, vi, ci, cr); default all.
    #[arg(long, value_delimiter = ',')]
    kinds: Option<Vec<String>>,
    /// The mesh's duration margin (`LegOptions::duration_margin`).
    #[arg(long)]
    margin: Option<f64>,
    /// LG points per interval (intervals then at most 1.25 s per point unless --max-interval).
    #[arg(long)]
    n: Option<usize>,
    /// Longest interval (s) of the mesh.
    #[arg(long)]
    max_interval: Option<f64>,
    /// No mesh refinement.
    #[arg(long)]
    no_refine: bool,
    /// Longest interval (s) of the coarse start mesh (0: no coarse start).
    #[arg(long)]
    coarse: Option<f64>,
    /// Write every solve as a CSV row here, to compare runs leg by leg.
    #[arg(long)]
    csv: Option<std::path::PathBuf>,
    /// Each mesh by the SQP alone, with its coarse start (the method before the interior
    /// point).
    #[arg(long)]
    sqp: bool,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() {
    // The solver's `tracing` events on stderr: RUST_LOG=uavmp_gpm=debug shows each iteration.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .try_init();
    let a = <Args as clap::Parser>::parse();
    let only = a.only.clone().unwrap_or_default();
    let per_class = a.per_class;
    let mut opts = LegOptions::default();
    if let Some(m) = a.margin {
        opts.duration_margin = m;
    }
    if let Some(n) = a.n {
        opts = opts.with_points(n);
    }
    if a.no_refine {
        opts.refine_above_m = None;
    }
    if let Some(h) = a.max_interval {
        opts.max_interval_s = h;
    }
    if a.sqp {
        opts.interior_point = None;
    }
    if let Some(h) = a.coarse {
        opts.coarse_start_interval_s = (h > 0.0).then_some(h);
    }
    let kinds: Vec<GuessKind> = match &a.kinds {
        Some(list) => {
            let k: Vec<GuessKind> = list.iter().filter_map(|g| GuessKind::parse(g)).collect();
            if k.len() != list.len() {
                eprintln!("--kinds: each of {list:?} must be one of si, bi, vi, ci, cr");
                std::process::exit(2);
            }
            k
        }
        None => GuessKind::ALL.to_vec(),
    };
    let mut rows: Vec<(usize, Row)> = Vec::new();
    let mut leg_id = 0;
    if only.is_empty() || only == "paper" {
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let edges = mission_graph(&m);
        let a = assign(&m, &CostTable::new(&edges), 1.0, 1).unwrap();
        println!("article mission legs (our assignment), GPM from each guess:");
        println!(
            "{:<22} {:>5} {:>15} {:>9} {:>5} {:>9} {:>9} {:>7}",
            "leg", "guess", "status", "t_f s", "QPs", "solve ms", "end err", "ratio"
        );
        for (uav, _, from, to) in legs_of(&m, &a) {
            let e = edges
                .iter()
                .find(|e| e.spec.from == from && e.spec.to == to)
                .unwrap();
            let ac = m.aircraft_type(&e.spec.aircraft);
            for &kind in &kinds {
                let run = solve_leg_from(
                    kind,
                    &e.spec.from_state,
                    &e.spec.to_state,
                    &m.obstacles,
                    &ac,
                    e.result.as_ref().ok(),
                    &opts,
                )
                .unwrap();
                let out = run.output();
                let ratio = run.guess.length_m / run.flown_length_m();
                println!(
                    "{:<22} {:>5} {:>15} {:>9.3} {:>5} {:>9.0} {:>9.2} {:>7.3}",
                    format!("UAV{uav} {from}→{to}"),
                    kind.name(),
                    out.status,
                    out.t_f_s,
                    out.iterations,
                    out.solve_ms,
                    out.verification.final_position_error_m,
                    ratio
                );
                rows.push((
                    leg_id,
                    Row {
                        class: "paper".into(),
                        kind,
                        converged: out.status == "converged",
                        t_f: out.t_f_s,
                        qps: out.iterations,
                        ms: out.solve_ms,
                        err_m: out.verification.final_position_error_m,
                        ratio,
                    },
                ));
            }
            leg_id += 1;
        }
    }
    if only.is_empty() || only == "random" {
        let ac = uavmp_model::Aircraft::default();
        println!("\nrandom legs, {per_class} per class (seed 1):");
        for class in LegClass::ALL {
            for leg in random_legs(class, per_class, 1, &ac) {
                for &kind in &kinds {
                    let run = solve_leg_from(
                        kind,
                        &leg.from,
                        &leg.to,
                        &leg.obstacles,
                        &ac,
                        Some(&leg.cbc),
                        &opts,
                    )
                    .unwrap();
                    let out = run.output();
                    let ratio = run.guess.length_m / run.flown_length_m();
                    rows.push((
                        leg_id,
                        Row {
                            class: class.name().into(),
                            kind,
                            converged: out.status == "converged",
                            t_f: out.t_f_s,
                            qps: out.iterations,
                            ms: out.solve_ms,
                            err_m: out.verification.final_position_error_m,
                            ratio,
                        },
                    ));
                }
                leg_id += 1;
                eprint!(".");
            }
        }
        eprintln!();
    }
    if let Some(path) = &a.csv {
        let mut csv = String::from("leg,class,guess,converged,t_f_s,qps,solve_ms,end_error_m\n");
        for (id, r) in &rows {
            csv.push_str(&format!(
                "{id},{},{},{},{:.6},{},{:.1},{:.3}\n",
                r.class,
                r.kind.name(),
                r.converged,
                r.t_f,
                r.qps,
                r.ms,
                r.err_m
            ));
        }
        std::fs::write(path, csv).expect("the --csv file is writable");
    }
    // Best optimum per leg over the guesses that converged.
    let mut best: BTreeMap<usize, f64> = BTreeMap::new();
    for (id, r) in &rows {
        if r.converged {
            let b = best.entry(*id).or_insert(f64::INFINITY);
            *b = b.min(r.t_f);
        }
    }
    println!(
        "\nper class and guess: converged, reached best (t_f within 0.1 s of the best found), median solve ms, median QPs, median end error m, median guess/flown length"
    );
    println!(
        "{:<6} {:>5} {:>11} {:>11} {:>9} {:>6} {:>9} {:>7} {:>9}",
        "class", "guess", "converged", "best", "solve ms", "QPs", "end err", "ratio", "max err"
    );
    let classes: Vec<String> = {
        let mut c: Vec<String> = rows.iter().map(|(_, r)| r.class.clone()).collect();
        c.dedup();
        c
    };
    for class in &classes {
        for &kind in &kinds {
            let sel: Vec<&(usize, Row)> = rows
                .iter()
                .filter(|(_, r)| &r.class == class && r.kind == kind)
                .collect();
            let n = sel.len();
            let conv = sel.iter().filter(|(_, r)| r.converged).count();
            let at_best = sel
                .iter()
                .filter(|(id, r)| r.converged && best.get(id).is_some_and(|b| r.t_f <= b + 0.1))
                .count();
            println!(
                "{:<6} {:>5} {:>5}/{:<5} {:>5}/{:<5} {:>9.0} {:>6.0} {:>9.2} {:>7.3} {:>9.2}",
                class,
                kind.name(),
                conv,
                n,
                at_best,
                n,
                median(sel.iter().map(|(_, r)| r.ms).collect()),
                median(sel.iter().map(|(_, r)| r.qps as f64).collect()),
                median(
                    sel.iter()
                        .filter(|(_, r)| r.converged)
                        .map(|(_, r)| r.err_m)
                        .collect()
                ),
                median(sel.iter().map(|(_, r)| r.ratio).collect()),
                sel.iter()
                    .filter(|(_, r)| r.converged)
                    .map(|(_, r)| r.err_m)
                    .fold(f64::NAN, f64::max),
            );
        }
    }
    let ci: Vec<&Row> = rows
        .iter()
        .map(|(_, r)| r)
        .filter(|r| r.kind == GuessKind::Ci)
        .collect();
    let ci_random: Vec<&&Row> = ci.iter().filter(|r| r.class != "paper").collect();
    println!(
        "\nCI overall: median solve {:.0} ms per leg, median end error {:.2} m, converged on {}/{} random legs",
        median(ci.iter().map(|r| r.ms).collect()),
        median(ci.iter().filter(|r| r.converged).map(|r| r.err_m).collect()),
        ci_random.iter().filter(|r| r.converged).count(),
        ci_random.len()
    );
}
