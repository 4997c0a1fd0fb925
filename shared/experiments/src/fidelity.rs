//! The fidelity experiment (`uavmp experiment fidelity`, docs/results.md "Fidelity"): seeded
//! small missions where GPM flies every edge, so that each way of choosing the assignment can
//! be judged by F under flown times — (a) the article's hierarchy on its cost, (b) on the
//! flight-time cost, (c) the closed loop from each, (d) the assignment that is optimal on the
//! flown costs of all edges. (a) − (d) is the price of the hierarchy.

use crate::{ExperimentError, write_text};
use rayon::prelude::*;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use uavmp_model::random::{RandomMissionSpec, random_mission};
use uavmp_model::{CostModel, Mission};
use uavmp_paths::{Edge, mission_graph};
use uavmp_pipeline::assignment::{CostTable, assign, evaluate_routes};
use uavmp_pipeline::refine::{DEFAULT_ROUNDS, closed_loop, flown_table};
use uavmp_pipeline::{PlanOptions, solve_planned_leg};
use uavmp_plot::{Figure, Markers, PALETTE, Panel, Shape, write};

#[derive(Debug, Clone)]
pub struct FidelityOptions {
    pub missions: usize,
    pub seed: u64,
}

impl Default for FidelityOptions {
    fn default() -> Self {
        FidelityOptions {
            missions: 6,
            seed: 1,
        }
    }
}

/// Shapes of the missions, taken in turn: (UAVs, targets, domes).
pub const SHAPES: [(usize, usize, usize); 2] = [(3, 6, 2), (4, 8, 3)];

/// The methods compared, in the table's order: the hierarchy and the closed loop on each
/// cost model of [`MODELS`], then the optimum on flown costs.
pub const METHODS: [&str; 7] = [
    "article",
    "flight_time",
    "calibrated",
    "loop_article",
    "loop_flight_time",
    "loop_calibrated",
    "optimal",
];

/// The stage-1 cost models the hierarchy and the loop start from.
const MODELS: [CostModel; 3] = [
    CostModel::Article,
    CostModel::FlightTime,
    CostModel::Calibrated,
];

/// Index of the optimum in [`METHODS`].
const OPTIMAL: usize = 6;

const HEADER: &str = "mission,uavs,targets,domes,legs,legs_failed,F_article,F_flight_time,F_calibrated,F_loop_article,F_loop_flight_time,F_loop_calibrated,F_optimal,optimal_proven,rounds_loop_article,rounds_loop_flight_time,rounds_loop_calibrated";

/// One mission's row.
#[derive(Debug, Clone, PartialEq)]
pub struct FidelityRow {
    pub mission: String,
    pub uavs: usize,
    pub targets: usize,
    pub domes: usize,
    pub legs: usize,
    pub legs_failed: usize,
    /// F under flown times of each method of [`METHODS`]; `None` where its assignment needs
    /// a leg GPM could not fly.
    pub f: [Option<f64>; 7],
    pub optimal_proven: bool,
    /// Rounds of the closed loop from each cost model.
    pub rounds: [usize; 3],
}

impl FidelityRow {
    fn csv(&self) -> String {
        let f: Vec<String> = self
            .f
            .iter()
            .map(|x| x.map_or(String::new(), |v| format!("{v:.3}")))
            .collect();
        let rounds: Vec<String> = self.rounds.iter().map(|r| r.to_string()).collect();
        format!(
            "{},{},{},{},{},{},{},{},{}",
            self.mission,
            self.uavs,
            self.targets,
            self.domes,
            self.legs,
            self.legs_failed,
            f.join(","),
            self.optimal_proven,
            rounds.join(",")
        )
    }

    fn parse(line: &str) -> Option<FidelityRow> {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 17 {
            return None;
        }
        let f = |s: &str| -> Option<Option<f64>> {
            if s.is_empty() {
                Some(None)
            } else {
                s.parse().ok().map(Some)
            }
        };
        Some(FidelityRow {
            mission: c[0].into(),
            uavs: c[1].parse().ok()?,
            targets: c[2].parse().ok()?,
            domes: c[3].parse().ok()?,
            legs: c[4].parse().ok()?,
            legs_failed: c[5].parse().ok()?,
            f: [
                f(c[6])?,
                f(c[7])?,
                f(c[8])?,
                f(c[9])?,
                f(c[10])?,
                f(c[11])?,
                f(c[12])?,
            ],
            optimal_proven: c[13].parse().ok()?,
            rounds: [
                c[14].parse().ok()?,
                c[15].parse().ok()?,
                c[16].parse().ok()?,
            ],
        })
    }
}

/// The seeded missions of a run.
pub fn fidelity_missions(opts: &FidelityOptions) -> Vec<Mission> {
    (0..opts.missions)
        .map(|k| {
            let (uavs, targets, obstacles) = SHAPES[k % SHAPES.len()];
            random_mission(&RandomMissionSpec {
                uavs,
                targets,
                obstacles,
                seed: opts.seed + k as u64,
            })
        })
        .collect()
}

/// F under `flown` of the assignment stage 2 picks on `edges`' own costs.
fn hierarchy_f(
    m: &Mission,
    edges: &[Edge],
    flown: &HashMap<usize, Option<f64>>,
    opts: &PlanOptions,
) -> Result<Option<f64>, ExperimentError> {
    let a = assign(
        m,
        &CostTable::new(edges),
        opts.assign_time_limit_s,
        opts.seed,
    )
    .map_err(|e| ExperimentError::Plan(e.to_string()))?;
    let routes: Vec<(u32, Vec<u32>)> = a
        .routes
        .iter()
        .map(|r| (r.uav as u32, r.targets.iter().map(|&t| t as u32).collect()))
        .collect();
    Ok(evaluate_routes(m, &flown_table(edges, flown), &routes).objective)
}

/// F of the closed loop's chosen round on `edges`, flying from `flown`; and its rounds.
fn loop_f(
    m: &Mission,
    edges: &[Edge],
    flown: &HashMap<usize, Option<f64>>,
    opts: &PlanOptions,
) -> Result<(Option<f64>, usize), ExperimentError> {
    let o = closed_loop(m, edges, opts, DEFAULT_ROUNDS, &mut |todo| {
        todo.iter().map(|l| (l.edge, flown[&l.edge])).collect()
    })
    .map_err(|e| ExperimentError::Plan(e.to_string()))?;
    let r = &o.refinement;
    Ok((r.rounds[r.chosen_round].objective_flown_s, r.rounds.len()))
}

/// Flies every feasible edge of `m` (GPM from `opts.guess`): t_f by edge index, `None`
/// where the leg did not converge.
pub fn fly_all_edges(
    m: &Mission,
    edges: &[Edge],
    opts: &PlanOptions,
    progress: &(dyn Fn() + Sync),
) -> HashMap<usize, Option<f64>> {
    edges
        .par_iter()
        .enumerate()
        .filter(|(_, e)| e.result.is_ok())
        .map(|(i, e)| {
            let r = solve_planned_leg(m, 0, 0, e, opts);
            progress();
            let t = &r.trajectory;
            (i, (t.status == "converged").then_some(t.t_f_s))
        })
        .collect()
}

/// One mission judged on its flown edges: the five methods' F under the flown times.
pub fn judge_mission(
    m: &Mission,
    edges: &[Edge],
    flown: &HashMap<usize, Option<f64>>,
    opts: &PlanOptions,
) -> Result<FidelityRow, ExperimentError> {
    let mut hierarchy = [None; 3];
    let mut looped = [None; 3];
    let mut rounds = [0; 3];
    for (k, model) in MODELS.into_iter().enumerate() {
        let mut mk = m.clone();
        mk.cost_model = model;
        let edges_k = mission_graph(&mk);
        debug_assert!(edges.iter().zip(&edges_k).all(|(a, b)| a.spec == b.spec));
        hierarchy[k] = hierarchy_f(&mk, &edges_k, flown, opts)?;
        (looped[k], rounds[k]) = loop_f(&mk, &edges_k, flown, opts)?;
    }
    let best = assign(
        m,
        &flown_table(&edges, &flown),
        opts.assign_time_limit_s,
        opts.seed,
    )
    .map_err(|e| ExperimentError::Plan(e.to_string()))?;
    Ok(FidelityRow {
        mission: m.name.clone(),
        uavs: m.uavs.len(),
        targets: m.targets.len(),
        domes: m.obstacles.len(),
        legs: flown.len(),
        legs_failed: flown.values().filter(|t| t.is_none()).count(),
        f: [
            hierarchy[0],
            hierarchy[1],
            hierarchy[2],
            looped[0],
            looped[1],
            looped[2],
            Some(best.objective),
        ],
        optimal_proven: best.proven_optimal,
        rounds,
    })
}

/// What the fidelity experiment wrote.
#[derive(Debug, Clone)]
pub struct FidelityReport {
    pub files: Vec<PathBuf>,
    pub rows: Vec<FidelityRow>,
}

/// `legs.csv`: the flown t_f of every edge of every mission done (`mission,edge,t_f_s`,
/// empty where the leg did not converge), so the methods can be judged again without
/// flying.
fn read_legs(path: &Path) -> HashMap<String, HashMap<usize, Option<f64>>> {
    let mut out: HashMap<String, HashMap<usize, Option<f64>>> = HashMap::new();
    let Ok(text) = std::fs::read_to_string(path) else {
        return out;
    };
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 3 {
            continue;
        }
        let Ok(edge) = c[1].parse::<usize>() else {
            continue;
        };
        let t_f = if c[2].is_empty() {
            None
        } else {
            match c[2].parse::<f64>() {
                Ok(t) => Some(t),
                Err(_) => continue,
            }
        };
        out.entry(c[0].to_string()).or_default().insert(edge, t_f);
    }
    out
}

fn append_legs(
    path: &Path,
    mission: &str,
    flown: &HashMap<usize, Option<f64>>,
) -> Result<(), ExperimentError> {
    use std::io::Write as _;
    let new = !path.exists();
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| ExperimentError::io(path, e))?;
    let mut text = String::new();
    if new {
        text.push_str("mission,edge,t_f_s\n");
    }
    let mut rows: Vec<_> = flown.iter().collect();
    rows.sort_by_key(|(i, _)| **i);
    for (i, t) in rows {
        let t = t.map_or(String::new(), |t| format!("{t:.9}"));
        writeln!(text, "{mission},{i},{t}").expect("a String takes writes");
    }
    f.write_all(text.as_bytes())
        .map_err(|e| ExperimentError::io(path, e))
}

/// Runs (or resumes: missions already in `out/fidelity.csv` are kept; legs already in
/// `out/legs.csv` are not flown again) the experiment. `progress(done, total)` counts legs
/// flown.
pub fn run_fidelity(
    out: &Path,
    opts: &FidelityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<FidelityReport, ExperimentError> {
    std::fs::create_dir_all(out).map_err(|e| ExperimentError::io(out, e))?;
    let file = out.join("fidelity.csv");
    let mut rows: Vec<FidelityRow> = match std::fs::read_to_string(&file) {
        Ok(t) => t.lines().skip(1).filter_map(FidelityRow::parse).collect(),
        Err(_) => Vec::new(),
    };
    let missions = fidelity_missions(opts);
    let todo: Vec<&Mission> = missions
        .iter()
        .filter(|m| !rows.iter().any(|r| r.mission == m.name))
        .collect();
    let total: usize = todo.iter().map(|m| mission_graph_size(m)).sum();
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
    let plan = PlanOptions::default();
    let legs_file = out.join("legs.csv");
    let cached = read_legs(&legs_file);
    for m in todo {
        let edges = mission_graph(m);
        let feasible = edges.iter().filter(|e| e.result.is_ok()).count();
        let flown = match cached.get(&m.name) {
            Some(f) if f.len() == feasible => f.clone(),
            _ => {
                let f = fly_all_edges(m, &edges, &plan, &tick);
                append_legs(&legs_file, &m.name, &f)?;
                f
            }
        };
        rows.push(judge_mission(m, &edges, &flown, &plan)?);
        let mut text = format!("{HEADER}\n");
        for r in &rows {
            writeln!(text, "{}", r.csv()).expect("a String takes writes");
        }
        write_text(&file, &text)?;
    }
    rows.retain(|r| missions.iter().any(|m| m.name == r.mission));
    let mut files = vec![file, legs_file];
    files.extend(write_summary(out, &rows)?);
    Ok(FidelityReport { files, rows })
}

/// Edges of a mission's graph (an upper bound of the legs to fly: infeasible ones are not).
fn mission_graph_size(m: &Mission) -> usize {
    uavmp_paths::edge_specs(m).len()
}

/// Gap (%) of a method's F over the optimum on flown costs.
fn gap(r: &FidelityRow, k: usize) -> Option<f64> {
    Some((r.f[k]? / r.f[OPTIMAL]? - 1.0) * 100.0)
}

/// `summary.csv` (per method: missions it flew, mean and largest gap over the optimum, and
/// how often it found it) and the figure of the gaps per mission.
fn write_summary(out: &Path, rows: &[FidelityRow]) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut t = String::from("method,missions,flyable,gap_mean_pct,gap_max_pct,optimum_found\n");
    for (k, name) in METHODS.iter().enumerate().take(OPTIMAL) {
        let gaps: Vec<f64> = rows.iter().filter_map(|r| gap(r, k)).collect();
        let mean = gaps.iter().sum::<f64>() / gaps.len().max(1) as f64;
        let max = gaps.iter().copied().fold(0.0, f64::max);
        let found = gaps.iter().filter(|g| g.abs() < 1e-6).count();
        writeln!(
            t,
            "{name},{},{},{mean:.3},{max:.3},{found}",
            rows.len(),
            gaps.len()
        )
        .expect("a String takes writes");
    }
    let summary = out.join("summary.csv");
    write_text(&summary, &t)?;
    let panel = Panel {
        title: "F under flown times over the optimum on flown costs".into(),
        x_label: "mission".into(),
        y_label: "gap (%)".into(),
        markers: METHODS[..OPTIMAL]
            .iter()
            .enumerate()
            .map(|(k, name)| Markers {
                label: Some((*name).into()),
                colour: PALETTE[k],
                // The hierarchy filled, the loop hollow.
                shape: [
                    Shape::Square,
                    Shape::Circle,
                    Shape::Cross,
                    Shape::HollowCircle,
                    Shape::HollowCircle,
                    Shape::HollowCircle,
                ][k],
                points: rows
                    .iter()
                    .enumerate()
                    .filter_map(|(i, r)| gap(r, k).map(|g| (i as f64, g)))
                    .collect(),
            })
            .collect(),
        x_categories: Some(
            rows.iter()
                .map(|r| format!("{}x{}", r.uavs, r.targets))
                .collect(),
        ),
        ..Panel::default()
    };
    let (svg, png) = write(
        &Figure {
            title: "Fidelity: the price of the hierarchy".into(),
            rows: 1,
            cols: 1,
            panels: vec![panel],
            width: 1000,
            height: 600,
        },
        &out.join("fidelity-gap"),
    )
    .map_err(|e| ExperimentError::Plot(e.to_string()))?;
    Ok(vec![summary, svg, png])
}
