//! SQP trace of one of the article's legs from one initial guess, for profiling stage 3:
//! `cargo run --release -p uavmp-pipeline --example leg_trace -- LEG GUESS` (LEG = 0..7 in
//! the order of `uavmp plan`, GUESS = si|bi|vi|ci|cr). Prints the solver's per-QP trace and
//! the totals.

use uavmp_gpm::LegOptions;
use uavmp_model::{PAPER_MISSION_JSON, parse_mission};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, assign};
use uavmp_pipeline::legs::solve_leg_from;
use uavmp_pipeline::plan::legs_of;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let leg: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let kind = args
        .get(2)
        .and_then(|s| GuessKind::parse(s))
        .unwrap_or(GuessKind::Ci);
    let m = parse_mission("paper", PAPER_MISSION_JSON).expect("embedded mission parses");
    let edges = mission_graph(&m);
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
    let mut opts = LegOptions::default();
    opts.sqp.verbose = true;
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
    let out = run.output();
    println!(
        "UAV{uav} {from}→{to} from {}: {} t_f {:.3} s, {} QPs, {:.0} ms, end error {:.2} m",
        kind.name(),
        out.status,
        out.t_f_s,
        out.iterations,
        out.solve_ms,
        out.verification.final_position_error_m
    );
}
