//! Stage 3 on the article's 8 legs and the first N legs of each class of the random study
//! (seed 1), from CI, one at a time, one line per leg: status, t_f, solve time, QPs (those
//! of the active-set method, its rejections), IPM iterations, the flown end error and the
//! worst bound excess (docs/decisions/0019):
//! `cargo run --release -p uavmp-pipeline --example flown_legs -- [N] [--no-paper]
//! [CLASS:K ...]` (CLASS:K: leg K of that class only, e.g. TOWO:85).
use uavmp_gpm::LegOptions;
use uavmp_model::{Aircraft, Obstacle, PAPER_MISSION_JSON, StateRad, parse_mission};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, assign};
use uavmp_pipeline::legs::solve_leg_from;
use uavmp_pipeline::plan::legs_of;

fn probe(
    name: &str,
    ac: &Aircraft,
    from: &StateRad,
    to: &StateRad,
    obs: &[Obstacle],
    cbc: Option<&uavmp_paths::PlannedPath>,
    opts: &LegOptions,
) -> f64 {
    let run = solve_leg_from(GuessKind::Ci, from, to, obs, ac, cbc, opts).expect("guess");
    let o = run.output();
    let v = &o.verification;
    let st = &run.solution.gpm.stats;
    println!(
        "{name:12} {:12} tf {:9.3} ms {:6.0} qps {:3} as {:3} rej {:3} ipm {:4} end {:6.2} worst {} {:.3}% {}",
        o.status,
        o.t_f_s,
        o.solve_ms,
        st.qps,
        st.active_set_qps,
        st.active_set_rejections,
        st.ipm_iterations,
        v.final_position_error_m,
        v.worst_bound.name,
        100.0 * v.worst_bound.share_of_range,
        o.reason.unwrap_or_default()
    );
    o.solve_ms
}

fn main() {
    let opts = LegOptions::default();
    let ac = Aircraft::default();
    let mut times = vec![];
    let args: Vec<String> = std::env::args().skip(1).collect();
    if !args.iter().any(|a| a == "--no-paper") {
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let edges = mission_graph(&m);
        let a = assign(&m, &CostTable::new(&edges), 1.0, 1).unwrap();
        for (i, (_uav, _, from, to)) in legs_of(&m, &a).into_iter().enumerate() {
            let e = edges
                .iter()
                .find(|e| e.spec.from == from && e.spec.to == to)
                .unwrap();
            times.push(probe(
                &format!("paper{i}"),
                &m.aircraft_type(&e.spec.aircraft),
                &e.spec.from_state,
                &e.spec.to_state,
                &m.obstacles,
                e.result.as_ref().ok(),
                &opts,
            ));
        }
    }
    // CLASS:K picks single legs; a plain number N takes the first N of every class.
    let picks: Vec<(LegClass, usize)> = args
        .iter()
        .filter_map(|a| a.split_once(':'))
        .filter_map(|(c, k)| {
            let class = LegClass::ALL
                .into_iter()
                .find(|x| x.name().eq_ignore_ascii_case(c))?;
            Some((class, k.parse().ok()?))
        })
        .collect();
    let n: usize = match args.iter().find_map(|a| a.parse().ok()) {
        Some(n) => n,
        None if picks.is_empty() => 1,
        None => 0,
    };
    let mut legs = Vec::new();
    for &(class, k) in &picks {
        legs.extend(
            random_legs(class, k + 1, 1, &ac)
                .pop()
                .map(|l| (class, k, l)),
        );
    }
    for class in LegClass::ALL {
        let first = random_legs(class, n, 1, &ac).into_iter().enumerate();
        legs.extend(first.map(|(k, l)| (class, k, l)));
    }
    for (class, k, leg) in legs {
        let name = format!("{}:{k}", class.name());
        times.push(probe(
            &name,
            &ac,
            &leg.from,
            &leg.to,
            &leg.obstacles,
            None,
            &opts,
        ));
    }
    times.sort_by(f64::total_cmp);
    if !times.is_empty() {
        let median = times[times.len() / 2];
        println!("median solve {median:.0} ms over {} legs", times.len());
    }
}
