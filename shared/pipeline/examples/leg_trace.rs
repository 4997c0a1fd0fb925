//! The solver's trace of one leg from one initial guess, for profiling stage 3:
//! `cargo run --release -p uavmp-pipeline --example leg_trace -- LEG GUESS` (LEG = 0..7, the
//! article's legs in the order of `uavmp plan`, or CLASS:K, leg K of a class of the random
//! study, e.g. BAWO:75, or of a kind of the hard-leg study, e.g. LOOP:4 (its leg id is the
//! kind's index × legs per kind + K); GUESS = si|bi|vi|ci|cr). With `--mission FILE` LEG is
//! a leg of that mission: FROM>TO as `uavmp plan` names them (e.g. target:11>target:26, the
//! graph's edge whichever UAV flies it) or an index into its assignment. Prints the solver's
//! per-iteration trace and the totals. `--coarse h` (after LEG GUESS) sets the coarse-start interval (s; 0: no coarse start),
//! `--sqp` solves by the SQP alone, `--no-refine` leaves out the refinement re-solve,
//! `RUST_LOG=uavmp_gpm=trace` also traces the warm-started active-set QPs.

use uavmp_gpm::LegOptions;
use uavmp_model::Aircraft;
use uavmp_model::{PAPER_MISSION_JSON, parse_mission};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::hard::{HardKind, hard_legs};
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, assign};
use uavmp_pipeline::legs::{LegOutput, solve_leg_from};
use uavmp_pipeline::plan::legs_of;

fn main() {
    // The solver's trace is `tracing` events: RUST_LOG=uavmp_gpm=trace shows the active-set
    // QPs and KKT sizes as well.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("uavmp_gpm=debug")),
        )
        .with_writer(std::io::stderr)
        .try_init();
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("0", String::as_str);
    let kind = args
        .get(2)
        .and_then(|s| GuessKind::parse(s))
        .unwrap_or(GuessKind::Ci);
    let mut opts = LegOptions::default();
    opts.sqp.verbose = true;
    if args.iter().any(|a| a == "--sqp") {
        opts.interior_point = None;
    }
    if args.iter().any(|a| a == "--no-refine") {
        opts.refine_above_m = None;
    }
    if let Some(h) = args
        .iter()
        .position(|a| a == "--coarse")
        .and_then(|i| args.get(i + 1)?.parse::<f64>().ok())
    {
        opts.coarse_start_interval_s = (h > 0.0).then_some(h);
    }
    let ac = Aircraft::default();
    // CLASS:K — the random study's leg K of that class (seed 1, as `uavmp experiment random`).
    if !which.contains('>')
        && let Some((class, k)) = which.split_once(':')
    {
        let Ok(k) = k.parse::<usize>() else {
            eprintln!("{which}: K is not a number");
            std::process::exit(2);
        };
        let random = LegClass::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(class))
            .and_then(|c| random_legs(c, k + 1, 1, &ac).pop())
            .map(|l| (l.from, l.to, l.obstacles));
        let hard = || {
            HardKind::ALL
                .into_iter()
                .find(|c| c.name().eq_ignore_ascii_case(class))
                .and_then(|c| hard_legs(c, k + 1, 1, &ac).pop())
                .map(|l| (l.from, l.to, l.obstacles))
        };
        let Some((from, to, obstacles)) = random.or_else(hard) else {
            eprintln!(
                "{which}: expected CLASS:K with CLASS one of BANO OONO TONO BAWO OOWO TOWO SHORT CLIMB HELIX DOME LOOP"
            );
            std::process::exit(2);
        };
        // The CBC path planned afresh (None), as the study does.
        let mut gac = ac;
        if let Some(r) = args
            .iter()
            .position(|a| a == "--guess-radius")
            .and_then(|i| args.get(i + 1)?.parse::<f64>().ok())
        {
            gac.r_h_m = r;
        }
        let guess =
            uavmp_paths::guess::build(kind, &from, &to, &obstacles, &gac, None).expect("guess");
        let run = uavmp_pipeline::legs::solve_leg_with(guess, &from, &to, &obstacles, &ac, &opts);
        report(which, kind, &run.output());
        return;
    }
    // `--mission FILE`: a leg of that mission instead of the article's, named FROM>TO as
    // `uavmp plan` prints them (e.g. target:11>target:26) or by its index.
    let m = match args
        .iter()
        .position(|a| a == "--mission")
        .and_then(|i| args.get(i + 1))
    {
        Some(f) => {
            let text = std::fs::read_to_string(f).unwrap_or_else(|e| {
                eprintln!("{f}: {e}");
                std::process::exit(2)
            });
            parse_mission(f, &text).unwrap_or_else(|e| {
                eprintln!("{f}: {e}");
                std::process::exit(2)
            })
        }
        None => parse_mission("paper", PAPER_MISSION_JSON).expect("embedded mission parses"),
    };
    let edges = mission_graph(&m);
    let (label, e) = match which.split_once('>') {
        // FROM>TO: that edge of the graph, whichever UAV the assignment gives it.
        Some((f, t)) => {
            let Some(e) = edges
                .iter()
                .find(|e| e.spec.from.to_string() == f && e.spec.to.to_string() == t)
            else {
                eprintln!("{which}: no such edge in the mission's graph");
                std::process::exit(2);
            };
            (which.to_string(), e)
        }
        None => {
            let Ok(leg) = which.parse::<usize>() else {
                eprintln!("{which}: expected an index, FROM>TO or CLASS:K");
                std::process::exit(2);
            };
            let a = assign(&m, &CostTable::new(&edges), 1.0, 1).expect("assignment");
            let legs = legs_of(&m, &a);
            let Some(&(uav, _, from, to)) = legs.get(leg) else {
                eprintln!("leg {leg} is out of range 0..{}", legs.len());
                std::process::exit(2);
            };
            let e = edges
                .iter()
                .find(|e| e.spec.from == from && e.spec.to == to)
                .expect("edge of the leg");
            (format!("UAV{uav} {from}→{to}"), e)
        }
    };
    let run = solve_leg_from(
        kind,
        &e.spec.from_state,
        &e.spec.to_state,
        &m.obstacles,
        &m.aircraft_type(&e.spec.aircraft),
        e.result.as_ref().ok(),
        &opts,
    )
    .expect("guess");
    report(&label, kind, &run.output());
}

fn report(leg: &str, kind: GuessKind, out: &LegOutput) {
    println!(
        "{leg} from {}: {} t_f {:.3} s, {} QPs, {:.0} ms, end error {:.2} m",
        kind.name(),
        out.status,
        out.t_f_s,
        out.iterations,
        out.solve_ms,
        out.verification.final_position_error_m
    );
    if let Some(r) = &out.reason {
        println!("  {r}");
    }
}
