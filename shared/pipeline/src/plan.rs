//! The whole mission in one process (`uavmp plan`): edge graph, assignment, every leg solved
//! by GPM in parallel from its guess, and the mission result document (docs/cli.md).

use crate::assignment::{AssignError, RouteSetEvaluation, article_table4, assign, evaluate_routes};
use crate::legs::{LegOutput, solve_leg_from};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;
use uavmp_assign::SolutionOutput;
use uavmp_gpm::LegOptions;
use uavmp_model::Mission;
use uavmp_paths::guess::GuessKind;
use uavmp_paths::{Edge, Node, mission_graph};

#[derive(Debug, Clone)]
pub struct PlanOptions {
    pub seed: u64,
    pub assign_time_limit_s: f64,
    pub guess: GuessKind,
    pub leg: LegOptions,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            seed: 1,
            assign_time_limit_s: 1.0,
            guess: GuessKind::Ci,
            leg: LegOptions::default(),
        }
    }
}

/// One leg of the result.
#[derive(Debug, Clone, Serialize)]
pub struct LegResult {
    pub uav: u32,
    /// Position of the leg in the UAV's route, from 0.
    pub index: usize,
    pub from: String,
    pub to: String,
    /// Stage 1's flight-time estimate (CBC length / mean boundary speed).
    pub estimate_s: f64,
    pub trajectory: LegOutput,
    /// When the trajectory did not converge: the CBC path's samples, [x, y, h], to fly instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_cbc_samples: Option<Vec<[f64; 3]>>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Timings {
    pub edges: f64,
    pub assignment: f64,
    pub legs: f64,
    pub total: f64,
}

/// The mission result document.
#[derive(Debug, Clone, Serialize)]
pub struct MissionResult {
    pub mission: String,
    pub assignment: SolutionOutput,
    /// For the article's mission: its own Table 4 assignment under our costs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub article_assignment: Option<RouteSetEvaluation>,
    pub legs: Vec<LegResult>,
    pub all_legs_converged: bool,
    pub timings_ms: Timings,
}

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Assign(#[from] AssignError),
    #[error("leg {from} → {to} of UAV {uav}: its edge has no feasible path, yet it was assigned")]
    MissingEdge { uav: u32, from: String, to: String },
}

/// The legs of an assignment: (uav id, index, from node, to node) in route order.
pub fn legs_of(m: &Mission, a: &SolutionOutput) -> Vec<(u32, usize, Node, Node)> {
    let mut out = Vec::new();
    for u in &m.uavs {
        let targets: Vec<u32> = a
            .routes
            .iter()
            .find(|r| r.uav == u.id as i64)
            .map(|r| r.targets.iter().map(|&t| t as u32).collect())
            .unwrap_or_default();
        let mut nodes = vec![Node::Entry(u.id)];
        nodes.extend(targets.into_iter().map(Node::Target));
        nodes.push(Node::Exit(u.id));
        for (k, w) in nodes.windows(2).enumerate() {
            out.push((u.id, k, w[0], w[1]));
        }
    }
    out
}

fn find_edge<'a>(edges: &'a [Edge], from: Node, to: Node, aircraft: &str) -> Option<&'a Edge> {
    edges
        .iter()
        .find(|e| e.spec.from == from && e.spec.to == to && e.spec.aircraft == aircraft)
}

/// Plans a mission; `progress(done, total)` is called as legs finish.
pub fn plan_mission(
    m: &Mission,
    opts: &PlanOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MissionResult, PlanError> {
    let t0 = Instant::now();
    let edges = mission_graph(m);
    let t_edges = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    let assignment = assign(m, &edges, opts.assign_time_limit_s, opts.seed)?;
    let t_assign = t1.elapsed().as_secs_f64() * 1e3;
    let article_assignment =
        (m.name == "paper-3uav-5tgt").then(|| evaluate_routes(m, &edges, &article_table4()));
    let jobs = legs_of(m, &assignment);
    let mut prepared = Vec::with_capacity(jobs.len());
    for (uav, index, from, to) in jobs {
        let u = m
            .uavs
            .iter()
            .find(|u| u.id == uav)
            .expect("legs come from the mission's UAVs");
        let edge = find_edge(&edges, from, to, &u.aircraft)
            .filter(|e| e.result.is_ok())
            .ok_or(PlanError::MissingEdge {
                uav,
                from: from.to_string(),
                to: to.to_string(),
            })?;
        prepared.push((uav, index, edge, m.aircraft_type(&u.aircraft)));
    }
    let t2 = Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = prepared.len();
    let legs: Vec<LegResult> = prepared
        .par_iter()
        .map(|(uav, index, edge, ac)| {
            let cbc = edge.result.as_ref().ok();
            let run = solve_leg_from(
                opts.guess,
                &edge.spec.from_state,
                &edge.spec.to_state,
                &m.obstacles,
                ac,
                cbc,
                &opts.leg,
            )
            .expect("the CBC path exists, so every guess can be built");
            let trajectory = run.output();
            let converged = trajectory.status == "converged";
            let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            progress(n, total);
            LegResult {
                uav: *uav,
                index: *index,
                from: edge.spec.from.to_string(),
                to: edge.spec.to.to_string(),
                estimate_s: edge.cost_s().unwrap_or(f64::NAN),
                trajectory,
                fallback_cbc_samples: (!converged).then(|| edge.record().samples),
            }
        })
        .collect();
    let t_legs = t2.elapsed().as_secs_f64() * 1e3;
    let all_legs_converged = legs.iter().all(|l| l.trajectory.status == "converged");
    Ok(MissionResult {
        mission: m.name.clone(),
        assignment,
        article_assignment,
        legs,
        all_legs_converged,
        timings_ms: Timings {
            edges: t_edges,
            assignment: t_assign,
            legs: t_legs,
            total: t0.elapsed().as_secs_f64() * 1e3,
        },
    })
}
