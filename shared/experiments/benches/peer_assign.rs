//! Stage 2 against OR-Tools, side by side in one run, on the min-max mTSP benchmark (TSPLIB
//! eil51, berlin52, eil76, rat99 with 2, 3, 5 and 7 salesmen from node 1; docs/benchmarks.md
//! "Peer: OR-Tools"): for each case our heuristic, then OR-Tools' routing solver
//! (shared/experiments/peer/ortools_mtsp.py, in a venv under the target directory with
//! `ortools` pinned to `ORTOOLS_VERSION`), each with the same time limit on one core, one at
//! a time; both longest tours beside LKH-3's.
//!
//! `cargo bench -p uavmp-experiments --bench peer_assign -- --tsplib-dir DIR [FILTER]
//! [--seconds S] [--span-coefficient C]`. Without python3, pip or the network it prints
//! SKIPPED and why.

#[path = "peer/venv.rs"]
mod venv;

use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;
use uavmp_assign::tsplib::{LKH3_LONGEST_TOUR, SALESMEN, min_max_mtsp, parse_tsplib};
use uavmp_assign::{HeuristicOptions, solve_heuristic};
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
    /// Time limit of each solve, ours and OR-Tools' (s).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// OR-Tools' global span cost coefficient: the weight of the longest tour against the
    /// sum of the tours in its objective.
    #[arg(long, default_value_t = 100)]
    span_coefficient: u64,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// OR-Tools' answer on one case.
struct Theirs {
    longest: Option<f64>,
    solve_s: f64,
    status: String,
}

fn ortools(py: &Path, script: &Path, instance: &Value) -> Result<Theirs, String> {
    let mut child = Command::new(py)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", py.display()))?;
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(instance.to_string().as_bytes())
        .map_err(|e| format!("writing the instance: {e}"))?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "ortools_mtsp.py failed: {}",
            err.trim().lines().last().unwrap_or("")
        ));
    }
    let v: Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("ortools_mtsp.py printed no JSON: {e}"))?;
    Ok(Theirs {
        longest: v["longest"].as_f64(),
        solve_s: v["solve_s"].as_f64().unwrap_or(f64::NAN),
        status: v["status"].as_str().unwrap_or("?").to_string(),
    })
}

fn main() {
    let a = <Args as clap::Parser>::parse();
    let Some(dir) = a.tsplib_dir.clone().filter(|d| d.is_dir()) else {
        skip("TSPLIB files not found (pass --tsplib-dir, a folder of TSPLIB .tsp files)");
    };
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
        let points: Vec<[f64; 2]> = tsp.nodes.iter().map(|&(_, x, y)| [x, y]).collect();
        for (k, &m) in SALESMEN.iter().enumerate() {
            if a.filter
                .as_ref()
                .is_some_and(|f| !format!("{name}-m{m}").contains(f.as_str()))
            {
                continue;
            }
            let (p, _) = min_max_mtsp(&tsp, m).expect("a valid instance");
            let ho = HeuristicOptions {
                time_limit_s: s,
                seed: 1,
                ..Default::default()
            };
            let t = Instant::now();
            let h = solve_heuristic(&p, &ho);
            let ours_s = t.elapsed().as_secs_f64();
            let ours = p.evaluate(&h.assignment).expect("feasible").max;
            let inst = json!({"points": points, "m": m, "depot": 0, "time_limit_s": s,
                              "span_coefficient": a.span_coefficient});
            let gap = |v: f64| 100.0 * (v - refs[k]) / refs[k];
            ours_gaps.push(gap(ours));
            let theirs = match ortools(&py, &script, &inst) {
                Ok(t) => t,
                Err(e) => {
                    println!(
                        "| {name} | {m} | {:.2} | {ours:.2} | {:+.2} % | {ours_s:.1} s | {e} |",
                        refs[k],
                        gap(ours)
                    );
                    continue;
                }
            };
            let (their, their_gap) = match theirs.longest {
                Some(v) => {
                    their_gaps.push(gap(v));
                    (format!("{v:.2}"), format!("{:+.2} %", gap(v)))
                }
                None => ("none".to_string(), "—".to_string()),
            };
            println!(
                "| {name} | {m} | {:.2} | {ours:.2} | {:+.2} % | {ours_s:.1} s | {their} | {their_gap} | {:.1} s | {} |",
                refs[k],
                gap(ours),
                theirs.solve_s,
                theirs.status
            );
        }
    }
    let summary = |g: &[f64]| {
        let worst = g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = g.iter().sum::<f64>() / g.len().max(1) as f64;
        format!(
            "mean {mean:+.2} %, worst {worst:+.2} % over {} cases",
            g.len()
        )
    };
    println!();
    println!(
        "gap to LKH-3: ours {}; OR-Tools {}",
        summary(&ours_gaps),
        summary(&their_gaps)
    );
}
