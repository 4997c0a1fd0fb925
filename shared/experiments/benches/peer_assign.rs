//! Stage 2 against OR-Tools, side by side in one run (docs/benchmarks.md "Peer: OR-Tools"):
//! for each case our heuristic, then OR-Tools' routing solver
//! (shared/experiments/peer/ortools_mtsp.py, in a venv under the target directory with
//! `ortools` pinned to `ORTOOLS_VERSION`), each with the same time limit on one core, one at
//! a time; OR-Tools' routes are scored by our own `Problem::evaluate`. Two sets: the
//! article-shaped missions of the random study's missions table (stage 1's flight times,
//! λ = 0.5, F = λ·Σ + (1 − λ)·max), and with `--tsplib-dir` the min-max mTSP benchmark
//! (TSPLIB eil51, berlin52, eil76, rat99 with 2, 3, 5 and 7 salesmen from node 1) beside
//! LKH-3's longest tours.
//!
//! `cargo bench -p uavmp-experiments --bench peer_assign -- [--tsplib-dir DIR] [FILTER]
//! [--seconds S] [--mission-seconds S] [--span-coefficient C]`. Without python3, pip or the
//! network it prints SKIPPED and why.

#[path = "peer/venv.rs"]
mod venv;

use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;
use uavmp_assign::tsplib::{LKH3_LONGEST_TOUR, SALESMEN, min_max_mtsp, parse_tsplib};
use uavmp_assign::{Assignment, HeuristicOptions, Problem, parse_problem, solve_heuristic};
use uavmp_experiments::random::study_missions;
use uavmp_model::random::random_mission;
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, problem_document};
use venv::{skip, target_dir};

/// The OR-Tools release installed into the venv.
const ORTOOLS_VERSION: &str = "9.15.6755";

#[derive(clap::Parser)]
struct Args {
    /// Run the cases whose name (e.g. eil51-m2) contains this.
    filter: Option<String>,
    /// A folder of TSPLIB .tsp files (eil51, berlin52, eil76, rat99).
    #[arg(long)]
    tsplib_dir: Option<PathBuf>,
    /// Time limit of each min-max mTSP solve, ours and OR-Tools' (s).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Time limit of each mission's solve, ours and OR-Tools' (s; `uavmp plan` gives
    /// stage 2 one second).
    #[arg(long, default_value_t = 1.0)]
    mission_seconds: f64,
    /// OR-Tools' global span cost coefficient on the min-max mTSP: the weight of the
    /// longest tour against the sum of the tours in its objective (the missions' objective,
    /// λ = 0.5, fixes both weights: this has no effect there).
    #[arg(long, default_value_t = 100)]
    span_coefficient: u64,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// OR-Tools' answer on one case, scored by our evaluation.
struct Theirs {
    /// (objective, longest route) of its routes; `None` without a solution or when our
    /// evaluation refuses its routes (the status then says why).
    score: Option<(f64, f64)>,
    solve_s: f64,
    status: String,
}

/// Solves `p` by OR-Tools in `seconds`.
fn ortools(
    py: &Path,
    script: &Path,
    p: &Problem,
    seconds: f64,
    span: u64,
) -> Result<Theirs, String> {
    let n = p.n_targets();
    let matrices: Vec<Vec<Vec<Option<f64>>>> = (0..p.n_uavs())
        .map(|u| {
            (0..=n)
                .map(|a| {
                    (0..=n)
                        .map(|b| Some(p.cost(u, a, b)).filter(|c| c.is_finite()))
                        .collect()
                })
                .collect()
        })
        .collect();
    let instance = json!({"lambda": p.lambda(), "matrices": matrices, "time_limit_s": seconds,
                          "span_coefficient": span});
    let mut child = Command::new(py)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", py.display()))?;
    // A script that dies before it reads (an import error) breaks the pipe: its stderr
    // says why, so it is read either way.
    let written = child
        .stdin
        .take()
        .expect("piped")
        .write_all(instance.to_string().as_bytes());
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if written.is_err() || !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "ortools_mtsp.py failed: {}",
            err.trim().lines().last().unwrap_or("")
        ));
    }
    let v: Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("ortools_mtsp.py printed no JSON: {e}"))?;
    let routes: Option<Vec<Vec<usize>>> = serde_json::from_value(v["routes"].clone())
        .map_err(|e| format!("ortools_mtsp.py's routes: {e}"))?;
    let mut status = v["status"].as_str().unwrap_or("?").to_string();
    let score = match routes.map(|routes| p.evaluate(&Assignment { routes })) {
        Some(Ok(e)) => Some((e.objective, e.max)),
        Some(Err(e)) => {
            status = format!("{status}; its routes refused: {e}");
            None
        }
        None => None,
    };
    Ok(Theirs {
        score,
        solve_s: v["solve_s"].as_f64().unwrap_or(f64::NAN),
        status,
    })
}

/// Ours on `p` in `seconds`: (objective, longest route, time).
fn ours(p: &Problem, seconds: f64) -> (f64, f64, f64) {
    let ho = HeuristicOptions {
        time_limit_s: seconds,
        seed: 1,
        ..Default::default()
    };
    let t = Instant::now();
    let h = solve_heuristic(p, &ho);
    let secs = t.elapsed().as_secs_f64();
    let e = p
        .evaluate(&h.assignment)
        .expect("the heuristic's routes are feasible");
    (e.objective, e.max, secs)
}

/// OR-Tools' cells of a table row: its value (`pick` of its score), the value's gap to
/// `reference` (also pushed to `gaps`), its time and its status.
fn cells(
    r: Result<Theirs, String>,
    pick: fn((f64, f64)) -> f64,
    reference: f64,
    decimals: usize,
    gaps: &mut Vec<f64>,
) -> [String; 4] {
    match r {
        Ok(t) => {
            let time = format!("{:.1} s", t.solve_s);
            match t.score.map(pick) {
                Some(v) => {
                    let g = 100.0 * (v - reference) / reference;
                    gaps.push(g);
                    [
                        format!("{v:.decimals$}"),
                        format!("{g:+.2} %"),
                        time,
                        t.status,
                    ]
                }
                None => ["none".into(), "—".into(), time, t.status],
            }
        }
        Err(e) => ["—".into(), "—".into(), "—".into(), e],
    }
}

fn mean_worst(g: &[f64]) -> String {
    if g.is_empty() {
        return "no cases".into();
    }
    let worst = g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mean = g.iter().sum::<f64>() / g.len().max(1) as f64;
    format!(
        "mean {mean:+.2} %, worst {worst:+.2} % over {} cases",
        g.len()
    )
}

/// The article-shaped missions: F of ours and of OR-Tools, OR-Tools' gap to ours.
fn missions(py: &Path, script: &Path, a: &Args) {
    let s = a.mission_seconds;
    println!(
        "## Article-shaped missions (stage 1's flight times, λ = 0.5): ours against OR-Tools {ORTOOLS_VERSION}, {s} s each"
    );
    println!();
    println!(
        "| mission | edges | ours F (s) | time | OR-Tools F (s) | vs ours | time | OR-Tools status |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut gaps = Vec::new();
    for spec in study_missions(5, 1) {
        let m = random_mission(&spec);
        if a.filter
            .as_ref()
            .is_some_and(|f| !m.name.contains(f.as_str()))
        {
            continue;
        }
        let edges = mission_graph(&m);
        let doc = problem_document(&m, &CostTable::new(&edges), s, 1);
        let p = parse_problem(&doc.to_string())
            .expect("a valid PROBLEM")
            .problem;
        let (f, _, secs) = ours(&p, s);
        let [their, gap, t, status] = cells(
            ortools(py, script, &p, s, a.span_coefficient),
            |(objective, _)| objective,
            f,
            1,
            &mut gaps,
        );
        println!(
            "| {} | {} | {f:.1} | {secs:.1} s | {their} | {gap} | {t} | {status} |",
            m.name,
            edges.len()
        );
    }
    println!();
    println!("OR-Tools' F against ours: {}", mean_worst(&gaps));
    println!();
}

fn main() {
    let a = <Args as clap::Parser>::parse();
    let target = target_dir();
    let scratch = target.join("tmp").join("peer-assign");
    if let Err(e) = std::fs::create_dir_all(&scratch) {
        skip(&format!("cannot create {}: {e}", scratch.display()));
    }
    let probe = format!(
        "import ortools\n\
         assert ortools.__version__ == '{ORTOOLS_VERSION}', ortools.__version__\n\
         from ortools.constraint_solver import pywrapcp\n"
    );
    let py = match venv::ensure(
        &target,
        "peer-assign-venv",
        &[&format!("ortools=={ORTOOLS_VERSION}")],
        &probe,
        &scratch,
    ) {
        Ok(p) => p,
        Err(e) => skip(&e),
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("peer/ortools_mtsp.py");
    missions(&py, &script, &a);
    let Some(dir) = a.tsplib_dir.clone().filter(|d| d.is_dir()) else {
        println!(
            "min-max mTSP: TSPLIB files not found (pass --tsplib-dir, a folder of TSPLIB .tsp files): skipped"
        );
        return;
    };
    let s = a.seconds;
    println!(
        "## Min-max mTSP: ours against OR-Tools {ORTOOLS_VERSION} (GLS, span coefficient {}), {s} s each, one at a time",
        a.span_coefficient
    );
    println!();
    println!(
        "| instance | m | LKH-3 | ours | gap | time | OR-Tools | gap | time | OR-Tools status |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let (mut ours_gaps, mut their_gaps) = (Vec::new(), Vec::new());
    for (name, refs) in LKH3_LONGEST_TOUR {
        let path = dir.join(format!("{name}.tsp"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            println!("| {name} | — | {} missing: skipped |", path.display());
            continue;
        };
        let tsp = parse_tsplib(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for (k, &m) in SALESMEN.iter().enumerate() {
            if a.filter
                .as_ref()
                .is_some_and(|f| !format!("{name}-m{m}").contains(f.as_str()))
            {
                continue;
            }
            let (p, _) = min_max_mtsp(&tsp, m).expect("a valid instance");
            let (_, longest, secs) = ours(&p, s);
            let gap = |v: f64| 100.0 * (v - refs[k]) / refs[k];
            ours_gaps.push(gap(longest));
            let [their, their_gap, t, status] = cells(
                ortools(&py, &script, &p, s, a.span_coefficient),
                |(_, longest)| longest,
                refs[k],
                2,
                &mut their_gaps,
            );
            println!(
                "| {name} | {m} | {:.2} | {longest:.2} | {:+.2} % | {secs:.1} s | {their} | {their_gap} | {t} | {status} |",
                refs[k],
                gap(longest),
            );
        }
    }
    println!();
    println!(
        "gap to LKH-3: ours {}; OR-Tools {}",
        mean_worst(&ours_gaps),
        mean_worst(&their_gaps)
    );
}
