//! The subcommands: each reads its input, calls a library and prints JSON or a summary.

use anyhow::{Context, Result, bail};
use serde_json::json;
use std::io::Write;
use std::path::Path;
use uavmp_model::{
    InputError, Mission, PAPER_MISSION_JSON, PathRequest, load_mission, parse_mission,
};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::{EdgeRecord, graph, mission_graph};
use uavmp_pipeline::{
    CostTable, LegRequest, PlanOptions, plan_mission, problem_document, run_leg_request,
};

fn print_json(v: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")?;
    Ok(())
}

/// Reads a request file of at most 4 MiB.
fn read_text(path: &Path) -> Result<String, InputError> {
    let name = path.display().to_string();
    let meta = std::fs::metadata(path)
        .map_err(|e| InputError::single(&name, "", format!("cannot read: {e}")))?;
    if meta.len() > uavmp_model::validate::MAX_FILE_BYTES {
        return Err(InputError::single(
            &name,
            "",
            format!("file is {} bytes, more than the limit of 4 MiB", meta.len()),
        ));
    }
    std::fs::read_to_string(path)
        .map_err(|e| InputError::single(&name, "", format!("cannot read: {e}")))
}

pub fn edges(mission: &Path, problem: bool, no_samples: bool) -> Result<()> {
    let m = load_mission(mission)?;
    let edges = mission_graph(&m);
    if problem {
        return print_json(&problem_document(&m, &CostTable::new(&edges), 1.0, 1));
    }
    let records: Vec<EdgeRecord> = edges
        .iter()
        .map(|e| {
            let mut r = e.record();
            if no_samples {
                r.samples.clear();
            }
            r
        })
        .collect();
    print_json(&json!({"mission": m.name, "edges": records}))
}

pub fn path(request: &Path) -> Result<()> {
    let text = read_text(request)?;
    let req = PathRequest::parse(&request.display().to_string(), &text)?;
    let spec = graph::EdgeSpec {
        from: graph::Node::Entry(0),
        to: graph::Node::Exit(0),
        aircraft: "request".into(),
        from_state: req.from.to_rad(),
        to_state: req.to.to_rad(),
    };
    let edge = graph::plan_edge(&spec, &req.obstacles, &req.aircraft(), Default::default());
    let mut rec = edge.record();
    rec.from = "from".into();
    rec.to = "to".into();
    print_json(&rec)
}

pub fn assign(problem: &Path) -> Result<()> {
    let text = read_text(problem)?;
    let out = uavmp_assign::solve_problem_json(&text).map_err(|e| match e {
        uavmp_assign::ProblemFileError::Solve(s) => anyhow::anyhow!("{}: {s}", problem.display()),
        other => anyhow::Error::new(InputError::single(
            &problem.display().to_string(),
            "",
            other.to_string(),
        )),
    })?;
    print_json(&out)
}

/// `uavmp mission random`: a valid seeded mission, geodetic about `origin` when given.
pub fn random_mission(
    uavs: usize,
    targets: usize,
    domes: usize,
    seed: u64,
    origin: Option<uavmp_model::Origin>,
    out: Option<&Path>,
) -> Result<()> {
    use uavmp_model::validate::{MAX_OBSTACLES, MAX_TARGETS, MAX_UAVS};
    for (name, v, lo, hi) in [
        ("--uavs", uavs, 1, MAX_UAVS),
        ("--targets", targets, 0, MAX_TARGETS),
        ("--domes", domes, 0, MAX_OBSTACLES),
    ] {
        if !(lo..=hi).contains(&v) {
            bail!(InputError::single(
                "command line",
                name,
                format!("{v} is outside [{lo}, {hi}]")
            ));
        }
    }
    let mut m = uavmp_model::random::random_mission(&uavmp_model::random::RandomMissionSpec {
        uavs,
        targets,
        obstacles: domes,
        seed,
    });
    m.origin = origin;
    let text = serde_json::to_string_pretty(&m)? + "\n";
    // What is written must read back as the same mission.
    parse_mission("generated mission", &text)?;
    match out {
        Some(p) => {
            std::fs::write(p, &text).with_context(|| format!("cannot write {}", p.display()))?;
            eprintln!(
                "{}: {} UAVs, {} targets, {} domes",
                p.display(),
                m.uavs.len(),
                m.targets.len(),
                m.obstacles.len()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}

/// `uavmp mission check`: the mission as the planner reads it, or its problems.
pub fn check_mission(mission: &Path) -> Result<()> {
    let m = load_mission(mission)?;
    print_json(&m)
}

/// A result was written, but a leg in it is not converged: exit code 3.
#[derive(Debug, thiserror::Error)]
#[error("{0} (the result is written; --allow-partial exits 0)")]
pub struct NotConverged(pub String);

/// `Err(NotConverged)` when `converged` is false and partial results are not allowed.
pub fn partial(converged: bool, allow_partial: bool) -> Result<()> {
    if converged || allow_partial {
        Ok(())
    } else {
        Err(NotConverged("not every leg converged to a flyable trajectory".into()).into())
    }
}

/// Prints the leg; whether it converged.
pub fn leg(request: &Path) -> Result<bool> {
    let text = read_text(request)?;
    let req = LegRequest::parse(&request.display().to_string(), &text)?;
    let out = run_leg_request(&req)?;
    print_json(&out)?;
    Ok(out.status == "converged")
}

fn load_or_default(mission: Option<&Path>) -> Result<Mission> {
    Ok(match mission {
        Some(p) => load_mission(p)?,
        None => parse_mission("embedded paper-3uav-5tgt", PAPER_MISSION_JSON)?,
    })
}

/// Plans and writes the result; whether every leg converged.
pub fn plan(
    mission: Option<&Path>,
    out: &Path,
    seed: u64,
    guess: &str,
    refine_rounds: Option<usize>,
    exports: &crate::output::ExportOpts,
) -> Result<bool> {
    if refine_rounds == Some(0) {
        bail!(InputError::single(
            "command line",
            "--refine-rounds",
            "must be at least 1"
        ));
    }
    let Some(guess) = GuessKind::parse(guess) else {
        bail!(InputError::single(
            "--guess",
            "",
            format!("\"{guess}\" is not one of si, bi, vi, ci, cr")
        ));
    };
    let m = load_or_default(mission)?;
    if !exports.export.is_empty() && m.origin.is_none() && exports.origin.is_none() {
        bail!(InputError::single(
            "command line",
            "--export",
            "the mission has no `origin`, so its plane has no place on the Earth: give one with --origin LAT,LON[,ALT_AMSL]"
        ));
    }
    crate::output::check_out_dir(out)?;
    println!(
        "mission {}: {} UAVs, {} targets, {} obstacles, λ = {}",
        m.name,
        m.uavs.len(),
        m.targets.len(),
        m.obstacles.len(),
        m.lambda
    );
    let opts = PlanOptions {
        seed,
        guess,
        ..PlanOptions::default()
    };
    let bar = crate::progress::Progress::new();
    let progress = |done: usize, total: usize| bar.show("GPM legs", done, total);
    // --refine-rounds over the mission's own `refine_rounds`.
    let r = match refine_rounds.or(m.refine_rounds.map(|n| n as usize)) {
        Some(n) => uavmp_pipeline::plan_mission_refined(&m, &opts, n, &progress),
        None => plan_mission(&m, &opts, &progress),
    };
    bar.finish();
    let r = r?;
    println!(
        "stage 1: edge graph in {:.0} ms; stage 2: assignment in {:.0} ms; stage 3: {} legs in {:.0} ms",
        r.timings_ms.edges,
        r.timings_ms.assignment,
        r.legs.len(),
        r.timings_ms.legs
    );
    println!(
        "\nassignment ({}):",
        if r.refinement.is_some() {
            "closed loop; C_i are flown t_f"
        } else if r.assignment.proven_optimal {
            "proven optimal"
        } else {
            "heuristic"
        }
    );
    println!("  {:>4}  {:<20} {:>10}", "UAV", "targets", "C_i (s)");
    for route in &r.assignment.routes {
        let t: Vec<String> = route.targets.iter().map(|t| t.to_string()).collect();
        println!(
            "  {:>4}  {:<20} {:>10.1}",
            route.uav,
            t.join(", "),
            route.cost
        );
    }
    println!(
        "  Σ C_i = {:.1} s, max C_i = {:.1} s, F = {:.1} s",
        r.assignment.sum, r.assignment.max, r.assignment.objective
    );
    if let Some(a) = &r.article_assignment {
        let f = a
            .objective
            .map_or("infeasible".to_string(), |f| format!("{f:.1} s"));
        println!(
            "  the article's Table 4 (UAV1: 5, 4; UAV2: 1, 2; UAV3: 3) under our costs: F = {f}"
        );
    }
    if let Some(f) = &r.refinement {
        println!(
            "\nclosed loop: {} rounds, stopped by {}; the plan is round {}'s",
            f.rounds.len(),
            f.stop,
            f.chosen_round + 1
        );
        println!(
            "  {:>5} {:<40} {:>13} {:>11} {:>5}",
            "round", "routes", "F assigned s", "F flown s", "legs"
        );
        for (k, round) in f.rounds.iter().enumerate() {
            let routes: Vec<String> = round
                .routes
                .iter()
                .map(|(u, t)| {
                    let t: Vec<String> = t.iter().map(|t| t.to_string()).collect();
                    format!("{u}: {}", t.join(","))
                })
                .collect();
            println!(
                "  {:>5} {:<40} {:>13.1} {:>11} {:>5}",
                k + 1,
                routes.join("; "),
                round.objective_assigned_s,
                round
                    .objective_flown_s
                    .map_or("not flown".to_string(), |f| format!("{f:.1}")),
                round.legs_solved
            );
        }
    }
    println!("\nlegs (GPM from {}):", guess.name());
    println!(
        "  {:>4} {:<20} {:>14} {:>9} {:>9} {:>6} {:>5} {:>9} {:>9} {:>8} {:>7} {:>6} {:>6}",
        "UAV",
        "leg",
        "status",
        "t_f (s)",
        "CBC (s)",
        "ratio",
        "its",
        "solve ms",
        "end err m",
        "clear m",
        "dive m",
        "V max",
        "δ≥.99"
    );
    for l in &r.legs {
        let t = &l.trajectory;
        let clear = t
            .verification
            .min_obstacle_clearance_m
            .map_or("-".to_string(), |c| format!("{c:.0}"));
        println!(
            "  {:>4} {:<20} {:>14} {:>9.2} {:>9.2} {:>6.3} {:>5} {:>9.0} {:>9.2} {:>8} {:>7.0} {:>6.1} {:>6.2}",
            l.uav,
            format!("{} → {}", l.from, l.to),
            t.status,
            t.t_f_s,
            l.estimate_s,
            l.estimate_s / t.t_f_s,
            t.iterations,
            t.solve_ms,
            t.verification.final_position_error_m,
            clear,
            t.flight.dive_below_start_m,
            t.flight.max_speed_mps,
            t.flight.full_throttle_share
        );
    }
    println!(
        "  ratio = CBC estimate / optimised t_f; its = solver iterations; dive = lowest altitude below the start; δ≥.99 = share of time at full throttle"
    );
    if !r.all_legs_converged {
        println!(
            "  NOT ALL LEGS CONVERGED to a flyable trajectory: their status and reason say why; they carry their CBC path as fallback in the result."
        );
    }
    let written = crate::output::write_result(out, &serde_json::to_value(&r)?, exports)?;
    println!(
        "\nresult: {} (+ {} CSV files, one per leg{})",
        written[0].display(),
        r.legs.len(),
        if written.len() > r.legs.len() + 1 {
            format!("; {} exported files", written.len() - r.legs.len() - 1)
        } else {
            String::new()
        }
    );
    Ok(r.all_legs_converged)
}
