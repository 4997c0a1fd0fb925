//! Closed-loop assignment (`uavmp plan --refine`, docs/method.md "Closed-loop assignment"):
//! after the legs of an assignment are optimised, their flown t_f replace those edges'
//! estimates, the assignment is solved again and its new legs optimised, until an assignment
//! repeats or the round budget ends. The plan returned is the round whose F under flown times
//! is lowest; every round is reported.

use crate::assignment::{CostTable, evaluate_routes};
use crate::plan::{
    LegResult, MissionResult, PlanError, PlanOptions, PlannedLeg, Timings, assign_mission, legs_of,
    solve_legs,
};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::time::Instant;
use uavmp_model::Mission;
use uavmp_paths::{Edge, mission_graph};

/// Rounds of assignment + optimisation `--refine` runs at most by default.
pub const DEFAULT_ROUNDS: usize = 5;

/// One round of the closed loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineRound {
    /// UAV id → its targets in order.
    pub routes: Vec<(u32, Vec<u32>)>,
    /// F of the assignment under the costs it was chosen on (estimates, and flown t_f of the
    /// legs earlier rounds optimised).
    pub objective_assigned_s: f64,
    /// F under the flown t_f of the assignment's own legs; absent when one did not converge.
    pub objective_flown_s: Option<f64>,
    /// Legs this round optimised (the others were flown in earlier rounds).
    pub legs_solved: usize,
}

/// What the closed loop did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    pub rounds: Vec<RefineRound>,
    /// Index of the round the plan's legs come from.
    pub chosen_round: usize,
    /// "repeated" (an assignment came back), "budget" (the round limit ended it) or
    /// "no_assignment_without_failed_legs" (every assignment left needs a leg GPM could not fly).
    pub stop: String,
}

/// What the closed loop did, with the flown t_f (`None`: GPM could not fly it) of every leg it
/// optimised, by edge index.
#[derive(Debug, Clone)]
pub struct LoopOutcome {
    pub refinement: Refinement,
    pub flown: HashMap<usize, Option<f64>>,
    pub t_assign_ms: f64,
}

/// The closed loop on a planned graph: `fly` is given the legs of each round whose edges are
/// not flown yet (one per edge) and returns each edge's flown t_f.
pub fn closed_loop(
    m: &Mission,
    edges: &[Edge],
    opts: &PlanOptions,
    rounds: usize,
    fly: &mut dyn FnMut(&[PlannedLeg]) -> Vec<(usize, Option<f64>)>,
) -> Result<LoopOutcome, PlanError> {
    let index = edge_index(edges);
    let mut flown: HashMap<usize, Option<f64>> = HashMap::new();
    let mut out_rounds: Vec<RefineRound> = Vec::new();
    let mut t_assign_ms = 0.0;
    let mut stop = "budget";
    for _ in 0..rounds.max(1) {
        let table = flown_table(edges, &flown);
        let a = match assign_mission(m, &table, opts) {
            Ok(a) => a,
            // Without the legs that failed no assignment is left: keep what the rounds had.
            Err(_) if !out_rounds.is_empty() => {
                stop = "no_assignment_without_failed_legs";
                break;
            }
            Err(e) => return Err(e),
        };
        t_assign_ms += a.t_assign_ms;
        let planned = planned_legs(m, &index, &a.legs);
        let routes = routes_of(&a.assignment);
        let repeated = out_rounds.iter().any(|r| r.routes == routes);
        let mut todo: Vec<PlannedLeg> = Vec::new();
        for l in &planned {
            if !flown.contains_key(&l.edge) && !todo.iter().any(|t| t.edge == l.edge) {
                todo.push(*l);
            }
        }
        flown.extend(fly(&todo));
        let objective_flown_s = planned
            .iter()
            .all(|l| flown.get(&l.edge).copied().flatten().is_some())
            .then(|| evaluate_routes(m, &flown_table(edges, &flown), &routes).objective)
            .flatten();
        out_rounds.push(RefineRound {
            routes,
            objective_assigned_s: a.assignment.objective,
            objective_flown_s,
            legs_solved: todo.len(),
        });
        if repeated {
            stop = "repeated";
            break;
        }
    }
    // The round with the lowest flown F (the first such); rounds with a failed leg only when
    // no round flew all its legs.
    let chosen_round = (0..out_rounds.len())
        .min_by(|&i, &j| {
            let key = |k: usize| out_rounds[k].objective_flown_s.unwrap_or(f64::INFINITY);
            key(i).total_cmp(&key(j)).then(i.cmp(&j))
        })
        .expect("at least one round");
    Ok(LoopOutcome {
        refinement: Refinement {
            rounds: out_rounds,
            chosen_round,
            stop: stop.into(),
        },
        flown,
        t_assign_ms,
    })
}

type EdgeIndex = HashMap<(uavmp_paths::Node, uavmp_paths::Node, String), usize>;

fn edge_index(edges: &[Edge]) -> EdgeIndex {
    edges
        .iter()
        .enumerate()
        .map(|(i, e)| ((e.spec.from, e.spec.to, e.spec.aircraft.clone()), i))
        .collect()
}

fn planned_legs(
    m: &Mission,
    index: &EdgeIndex,
    legs: &[(u32, usize, uavmp_paths::Node, uavmp_paths::Node)],
) -> Vec<PlannedLeg> {
    legs.iter()
        .map(|&(uav, idx, from, to)| {
            let ty = &m
                .uavs
                .iter()
                .find(|u| u.id == uav)
                .expect("a mission UAV")
                .aircraft;
            PlannedLeg {
                uav,
                index: idx,
                from,
                to,
                edge: index[&(from, to, ty.clone())],
            }
        })
        .collect()
}

/// Plans `m` with the closed loop, at most `rounds` rounds (≥ 1).
pub fn plan_mission_refined(
    m: &Mission,
    opts: &PlanOptions,
    rounds: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MissionResult, PlanError> {
    let t0 = Instant::now();
    let edges = mission_graph(m);
    let t_edges_ms = t0.elapsed().as_secs_f64() * 1e3;
    // Optimised legs by edge index: the trajectory depends on the edge alone.
    let mut solved: HashMap<usize, LegResult> = HashMap::new();
    let mut t_legs_ms = 0.0;
    let outcome = closed_loop(m, &edges, opts, rounds, &mut |todo| {
        let t1 = Instant::now();
        let legs: Vec<(usize, LegResult)> = todo
            .iter()
            .map(|l| l.edge)
            .zip(solve_legs(m, todo, &edges, opts, progress))
            .collect();
        t_legs_ms += t1.elapsed().as_secs_f64() * 1e3;
        let t_f = legs
            .iter()
            .map(|(e, l)| {
                (
                    *e,
                    (l.trajectory.status == "converged").then_some(l.trajectory.t_f_s),
                )
            })
            .collect();
        solved.extend(legs);
        t_f
    })?;
    let f = &outcome.refinement;
    // C_i of the chosen routes: flown t_f, and the estimate of a leg that failed.
    let table = CostTable::from_costs(edges.iter().enumerate().map(|(i, e)| {
        let cost = outcome
            .flown
            .get(&i)
            .copied()
            .flatten()
            .or_else(|| e.cost_s());
        (e.spec.from, e.spec.to, e.spec.aircraft.as_str(), cost)
    }));
    let assignment = assign_routes(m, &table, &f.rounds[f.chosen_round].routes);
    let index = edge_index(&edges);
    let legs: Vec<LegResult> = planned_legs(m, &index, &legs_of(m, &assignment))
        .into_iter()
        .map(|l| {
            let mut leg = solved[&l.edge].clone();
            leg.uav = l.uav;
            leg.index = l.index;
            leg
        })
        .collect();
    let all_legs_converged = legs.iter().all(|l| l.trajectory.status == "converged");
    Ok(MissionResult {
        mission: m.name.clone(),
        assignment,
        article_assignment: None,
        legs,
        all_legs_converged,
        timings_ms: Timings {
            edges: t_edges_ms,
            assignment: outcome.t_assign_ms,
            legs: t_legs_ms,
            total: t0.elapsed().as_secs_f64() * 1e3,
        },
        input: Some(m.clone()),
        refinement: Some(outcome.refinement),
    })
}

/// Edge costs with every optimised leg's flown t_f in place of its estimate
/// (`CostTable::with_flown`), by edge index.
pub fn flown_table<'a>(edges: &'a [Edge], flown: &HashMap<usize, Option<f64>>) -> CostTable<'a> {
    let by_key = flown
        .iter()
        .map(|(&i, &t_f)| {
            let s = &edges[i].spec;
            ((s.from, s.to, s.aircraft.as_str()), t_f)
        })
        .collect();
    CostTable::new(edges).with_flown(&by_key)
}

/// An assignment's routes as UAV id → targets, sorted by UAV.
pub fn routes_of(a: &uavmp_assign::SolutionOutput) -> Vec<(u32, Vec<u32>)> {
    let mut r: Vec<(u32, Vec<u32>)> = a
        .routes
        .iter()
        .map(|r| (r.uav as u32, r.targets.iter().map(|&t| t as u32).collect()))
        .collect();
    r.sort();
    r
}

/// The assignment document of given routes under `table` (C_i, Σ, max, F as stage 2 writes
/// them); optimality is not claimed.
pub fn assign_routes(
    m: &Mission,
    table: &CostTable,
    routes: &[(u32, Vec<u32>)],
) -> uavmp_assign::SolutionOutput {
    let e = evaluate_routes(m, table, routes);
    uavmp_assign::SolutionOutput {
        routes: e
            .routes
            .iter()
            .map(|(uav, targets, cost)| uavmp_assign::RouteOutput {
                uav: *uav as i64,
                targets: targets.iter().map(|&t| t as i64).collect(),
                cost: cost.unwrap_or(f64::NAN),
            })
            .collect(),
        sum: e.sum.unwrap_or(f64::NAN),
        max: e.max.unwrap_or(f64::NAN),
        objective: e.objective.unwrap_or(f64::NAN),
        proven_optimal: false,
    }
}
