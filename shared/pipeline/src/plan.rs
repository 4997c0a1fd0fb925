//! The whole mission in one process (`uavmp plan`): edge graph, assignment, every leg solved
//! by GPM in parallel from its guess, and the mission result document (docs/cli.md).

use crate::assignment::{
    AssignError, CostTable, RouteSetEvaluation, article_table4, assign, evaluate_routes,
    is_article_mission,
};
use crate::legs::{LegOutput, solve_leg_from};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use uavmp_assign::SolutionOutput;
use uavmp_gpm::LegOptions;
use uavmp_model::{Mission, Origin};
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
    /// The trajectory's samples on WGS-84, when the mission has an origin.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples_wgs84: Option<GeodeticSamples>,
}

/// Samples' positions and true courses on WGS-84, one per sample of the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeodeticSamples {
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    pub alt_amsl_m: Vec<f64>,
    pub course_true_deg: Vec<f64>,
}

impl GeodeticSamples {
    /// `states` rows are `[x, y, h, V, γ, ψ, ...]` (ψ in radians, the plane's course).
    pub fn of(origin: &Origin, states: &[Vec<f64>]) -> Self {
        let mut g = GeodeticSamples {
            lat_deg: Vec::with_capacity(states.len()),
            lon_deg: Vec::with_capacity(states.len()),
            alt_amsl_m: Vec::with_capacity(states.len()),
            course_true_deg: Vec::with_capacity(states.len()),
        };
        for s in states {
            let (lat, lon) = origin.to_lat_lon(s[0], s[1]);
            g.lat_deg.push(lat);
            g.lon_deg.push(lon);
            g.alt_amsl_m.push(s[2]);
            g.course_true_deg.push(
                origin
                    .course_to_true(s[0], s[1], s[5].to_degrees())
                    .rem_euclid(360.0),
            );
        }
        g
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Timings {
    pub edges: f64,
    pub assignment: f64,
    pub legs: f64,
    pub total: f64,
}

/// The mission result document. `L` is the type of a leg: the planner processes assemble it
/// from legs that arrive already encoded as JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MissionResult<L = LegResult> {
    pub mission: String,
    pub assignment: SolutionOutput,
    /// For the article's mission: its own Table 4 assignment under our costs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub article_assignment: Option<RouteSetEvaluation>,
    pub legs: Vec<L>,
    pub all_legs_converged: bool,
    pub timings_ms: Timings,
    /// The validated mission (plane coordinates, its origin when it has one): what
    /// `uavmp export` places on the Earth. Absent only in plans stored by older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<Mission>,
    /// The closed loop's rounds, when the plan was refined (`uavmp plan --refine`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refinement: Option<crate::refine::Refinement>,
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

fn find_edge(edges: &[Edge], from: Node, to: Node, aircraft: &str) -> Option<usize> {
    edges
        .iter()
        .position(|e| e.spec.from == from && e.spec.to == to && e.spec.aircraft == aircraft)
}

/// Stages 1 and 2 of a mission: its graph, its assignment and the legs to fly, each with the
/// index of its edge in `edges`. The planner processes run the same steps (stage 1 on
/// `edge-cost`, stage 2 through [`assign_mission`] on `assigner`) and hand the legs to
/// workers one at a time.
#[derive(Debug, Clone)]
pub struct PlanHead {
    pub edges: Vec<Edge>,
    pub assignment: SolutionOutput,
    pub article_assignment: Option<RouteSetEvaluation>,
    pub legs: Vec<PlannedLeg>,
    pub t_edges_ms: f64,
    pub t_assign_ms: f64,
}

/// One leg of an assignment, before its trajectory is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedLeg {
    pub uav: u32,
    /// Position of the leg in the UAV's route, from 0.
    pub index: usize,
    pub from: Node,
    pub to: Node,
    /// Index of the leg's edge in [`PlanHead::edges`].
    pub edge: usize,
}

/// Stage 2 of a mission on its edge costs: the assignment, the article's own Table 4 under
/// the same costs when the mission is the article's, and the legs to fly, each on a feasible
/// edge. The `assigner` process runs exactly this on the edge table it receives.
#[derive(Debug, Clone)]
pub struct Assigned {
    pub assignment: SolutionOutput,
    pub article_assignment: Option<RouteSetEvaluation>,
    /// (uav, index in its route, from, to) in route order.
    pub legs: Vec<(u32, usize, Node, Node)>,
    pub t_assign_ms: f64,
}

pub fn assign_mission(
    m: &Mission,
    costs: &CostTable,
    opts: &PlanOptions,
) -> Result<Assigned, PlanError> {
    let t1 = Instant::now();
    let assignment = assign(m, costs, opts.assign_time_limit_s, opts.seed)?;
    let t_assign_ms = t1.elapsed().as_secs_f64() * 1e3;
    let article_assignment =
        is_article_mission(m).then(|| evaluate_routes(m, costs, &article_table4()));
    let legs = legs_of(m, &assignment);
    for &(uav, _, from, to) in &legs {
        let u = m
            .uavs
            .iter()
            .find(|u| u.id == uav)
            .expect("legs come from the mission's UAVs");
        if costs.cost(from, to, &u.aircraft).is_none() {
            return Err(PlanError::MissingEdge {
                uav,
                from: from.to_string(),
                to: to.to_string(),
            });
        }
    }
    Ok(Assigned {
        assignment,
        article_assignment,
        legs,
        t_assign_ms,
    })
}

/// Edge graph, assignment and legs of a mission (the first half of [`plan_mission`]).
pub fn plan_head(m: &Mission, opts: &PlanOptions) -> Result<PlanHead, PlanError> {
    let t0 = Instant::now();
    let edges = mission_graph(m);
    let t_edges_ms = t0.elapsed().as_secs_f64() * 1e3;
    let a = assign_mission(m, &CostTable::new(&edges), opts)?;
    let legs = a
        .legs
        .iter()
        .map(|&(uav, index, from, to)| {
            let u = m.uavs.iter().find(|u| u.id == uav).expect("a mission UAV");
            let edge = find_edge(&edges, from, to, &u.aircraft).expect("a feasible edge");
            PlannedLeg {
                uav,
                index,
                from,
                to,
                edge,
            }
        })
        .collect();
    Ok(PlanHead {
        edges,
        assignment: a.assignment,
        article_assignment: a.article_assignment,
        legs,
        t_edges_ms,
        t_assign_ms: a.t_assign_ms,
    })
}

/// Plans the one edge `from → to` of UAV `uav`'s aircraft type, as the mission's graph does
/// (a worker that holds only the mission rebuilds its leg's CBC path with it).
pub fn plan_leg_edge(m: &Mission, uav: u32, from: Node, to: Node) -> Option<Edge> {
    let u = m.uavs.iter().find(|u| u.id == uav)?;
    let spec = uavmp_paths::edge_specs(m)
        .into_iter()
        .find(|s| s.from == from && s.to == to && s.aircraft == u.aircraft)?;
    Some(uavmp_paths::graph::plan_edge(
        &spec,
        &m.obstacles,
        &m.aircraft_type(&spec.aircraft),
        m.cost_model,
    ))
}

/// Solves one leg (stage 3) on its planned edge: the trajectory from the guess of
/// `opts.guess`, and the CBC samples as fallback when it does not converge.
pub fn solve_planned_leg(
    m: &Mission,
    uav: u32,
    index: usize,
    edge: &Edge,
    opts: &PlanOptions,
) -> LegResult {
    let ac = m.aircraft_type(&edge.spec.aircraft);
    let cbc = edge.result.as_ref().ok();
    let run = solve_leg_from(
        opts.guess,
        &edge.spec.from_state,
        &edge.spec.to_state,
        &m.obstacles,
        &ac,
        cbc,
        &opts.leg,
    )
    .expect("the CBC path exists, so every guess can be built");
    let trajectory = run.output();
    let converged = trajectory.status == "converged";
    LegResult {
        uav,
        index,
        from: edge.spec.from.to_string(),
        to: edge.spec.to.to_string(),
        estimate_s: edge.cost_s().unwrap_or(f64::NAN),
        samples_wgs84: m
            .origin
            .map(|o| GeodeticSamples::of(&o, &trajectory.samples.state)),
        trajectory,
        fallback_cbc_samples: (!converged).then(|| edge.record().samples),
    }
}

/// Solves `legs` on rayon's pool; the results in `legs`' order, `progress(done, total)` as
/// they finish. (Longest legs first was measured: no gain over rayon's work stealing, 21.3 /
/// 22.0 s against 23.2 / 21.3 s on the 7 × 34 mission; again as list scheduling, each thread
/// taking the longest leg left, on 2026-12-17: 11.0 / 11.2 s against 11.1 / 11.1 s there,
/// and a median of 0.807 against 0.812 s over 10 runs on the article's mission.)
pub fn solve_legs(
    m: &Mission,
    legs: &[PlannedLeg],
    edges: &[Edge],
    opts: &PlanOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<LegResult> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    legs.par_iter()
        .map(|l| {
            let r = solve_planned_leg(m, l.uav, l.index, &edges[l.edge], opts);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            progress(n, legs.len());
            r
        })
        .collect()
}

/// Plans a mission; `progress(done, total)` is called as legs finish.
pub fn plan_mission(
    m: &Mission,
    opts: &PlanOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MissionResult, PlanError> {
    let t0 = Instant::now();
    let head = plan_head(m, opts)?;
    let t2 = Instant::now();
    let legs = solve_legs(m, &head.legs, &head.edges, opts, progress);
    let t_legs = t2.elapsed().as_secs_f64() * 1e3;
    let all_legs_converged = legs.iter().all(|l| l.trajectory.status == "converged");
    Ok(MissionResult {
        mission: m.name.clone(),
        assignment: head.assignment,
        article_assignment: head.article_assignment,
        legs,
        all_legs_converged,
        timings_ms: Timings {
            edges: head.t_edges_ms,
            assignment: head.t_assign_ms,
            legs: t_legs,
            total: t0.elapsed().as_secs_f64() * 1e3,
        },
        input: Some(m.clone()),
        refinement: None,
    })
}
