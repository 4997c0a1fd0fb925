//! Stage 1 → stage 2: the mission's edge graph written as a PROBLEM document (the input of
//! `uavmp assign`), solved by the assignment library, and any route set (the article's
//! own Table 4, say) evaluated under our costs.

use serde::Serialize;
use serde_json::{Value, json};
use std::collections::HashMap;
use uavmp_assign::{SolutionOutput, parse_problem, solution_output, solve};
use uavmp_model::Mission;
use uavmp_paths::{Edge, Node};

/// Costs by (from, to, aircraft type); `None` for an infeasible edge.
#[derive(Debug)]
pub struct CostTable<'a> {
    costs: HashMap<(Node, Node, &'a str), Option<f64>>,
}

impl<'a> CostTable<'a> {
    /// The costs of a planned graph.
    pub fn new(edges: &'a [Edge]) -> Self {
        Self::from_costs(
            edges
                .iter()
                .map(|e| (e.spec.from, e.spec.to, e.spec.aircraft.as_str(), e.cost_s())),
        )
    }

    /// Costs from (from, to, aircraft type, cost) rows, as an edge table on the wire has them.
    pub fn from_costs(rows: impl IntoIterator<Item = (Node, Node, &'a str, Option<f64>)>) -> Self {
        let costs = rows
            .into_iter()
            .map(|(from, to, ty, cost)| ((from, to, ty), cost))
            .collect();
        CostTable { costs }
    }

    /// Whether the table has the edge (feasible or not).
    pub fn contains(&self, from: Node, to: Node, aircraft: &str) -> bool {
        self.costs.contains_key(&(from, to, aircraft))
    }

    pub fn cost(&self, from: Node, to: Node, aircraft: &str) -> Option<f64> {
        self.costs.get(&(from, to, aircraft)).copied().flatten()
    }

    /// The closed loop's costs (docs/method.md "Closed-loop assignment"): every flown edge's
    /// t_f in place of its estimate, and every other estimate scaled by the median
    /// flown/estimated ratio of the edges flown so far: without that, an estimate that is
    /// biased (the article's overestimates flown times by 10–20 %) makes the assignment whose
    /// legs were flown look better than every other, and the loop never leaves it. An edge GPM
    /// could not fly (`None`) is not offered to the assignment again. Flown edges the table
    /// does not have are ignored.
    pub fn with_flown(&self, flown: &HashMap<(Node, Node, &str), Option<f64>>) -> CostTable<'a> {
        let mut ratios: Vec<f64> = flown
            .iter()
            .filter_map(|(k, t_f)| Some(t_f.as_ref()? / self.costs.get(k).copied().flatten()?))
            .filter(|r| r.is_finite() && *r > 0.0)
            .collect();
        ratios.sort_by(f64::total_cmp);
        let scale = ratios.get(ratios.len() / 2).copied().unwrap_or(1.0);
        let costs = self
            .costs
            .iter()
            .map(|(&k, &estimate)| {
                let cost = match flown.get(&k) {
                    Some(t_f) => *t_f,
                    None => estimate.map(|c| c * scale),
                };
                (k, cost)
            })
            .collect();
        CostTable { costs }
    }
}

/// The PROBLEM document of a mission: per UAV its costs in the order of the mission's targets.
pub fn problem_document(m: &Mission, table: &CostTable, time_limit_s: f64, seed: u64) -> Value {
    let targets: Vec<u32> = m.targets.iter().map(|t| t.id).collect();
    let uavs: Vec<Value> = m
        .uavs
        .iter()
        .map(|u| {
            let ty = u.aircraft.as_str();
            let to_t: Vec<Option<f64>> = targets
                .iter()
                .map(|&t| table.cost(Node::Entry(u.id), Node::Target(t), ty))
                .collect();
            let to_exit: Vec<Option<f64>> = targets
                .iter()
                .map(|&t| table.cost(Node::Target(t), Node::Exit(u.id), ty))
                .collect();
            let tt: Vec<Vec<Option<f64>>> = targets
                .iter()
                .map(|&a| {
                    targets
                        .iter()
                        .map(|&b| {
                            if a == b {
                                Some(0.0)
                            } else {
                                table.cost(Node::Target(a), Node::Target(b), ty)
                            }
                        })
                        .collect()
                })
                .collect();
            json!({
                "id": u.id,
                "entry_to_target": to_t,
                "target_to_exit": to_exit,
                "entry_to_exit": table.cost(Node::Entry(u.id), Node::Exit(u.id), ty),
                "target_to_target": tt,
            })
        })
        .collect();
    json!({"lambda": m.lambda, "targets": targets, "uavs": uavs, "time_limit_s": time_limit_s, "seed": seed})
}

#[derive(Debug, thiserror::Error)]
pub enum AssignError {
    #[error("assignment: {0}")]
    Problem(#[from] uavmp_assign::ProblemFileError),
    #[error("assignment: {0}")]
    Solve(#[from] uavmp_assign::SolveError),
}

/// Solves the mission's assignment through its PROBLEM document.
pub fn assign(
    m: &Mission,
    costs: &CostTable,
    time_limit_s: f64,
    seed: u64,
) -> Result<SolutionOutput, AssignError> {
    let doc = problem_document(m, costs, time_limit_s, seed);
    let file = parse_problem(&doc.to_string())?;
    let solution = solve(&file.problem, &file.options())?;
    Ok(solution_output(&file, &solution))
}

/// A given route set evaluated under our costs.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct RouteSetEvaluation {
    pub routes: Vec<(u32, Vec<u32>, Option<f64>)>,
    pub sum: Option<f64>,
    pub max: Option<f64>,
    pub objective: Option<f64>,
}

/// C_i, Σ, max and F of `routes` (UAV id → ordered target ids) under the graph's costs; a
/// UAV missing from `routes` flies entry → exit. `None` where an edge is infeasible.
pub fn evaluate_routes(
    m: &Mission,
    table: &CostTable,
    routes: &[(u32, Vec<u32>)],
) -> RouteSetEvaluation {
    let mut out = Vec::new();
    for u in &m.uavs {
        let targets = routes
            .iter()
            .find(|(id, _)| *id == u.id)
            .map(|(_, t)| t.clone())
            .unwrap_or_default();
        let mut nodes = vec![Node::Entry(u.id)];
        nodes.extend(targets.iter().map(|&t| Node::Target(t)));
        nodes.push(Node::Exit(u.id));
        let cost = nodes
            .windows(2)
            .map(|w| table.cost(w[0], w[1], &u.aircraft))
            .sum::<Option<f64>>();
        out.push((u.id, targets, cost));
    }
    let costs: Option<Vec<f64>> = out.iter().map(|r| r.2).collect();
    let (sum, max, objective) = match costs {
        Some(c) => {
            let sum: f64 = c.iter().sum();
            let max = c.iter().copied().fold(0.0, f64::max);
            (
                Some(sum),
                Some(max),
                Some(m.lambda * sum + (1.0 - m.lambda) * max),
            )
        }
        None => (None, None, None),
    };
    RouteSetEvaluation {
        routes: out,
        sum,
        max,
        objective,
    }
}

/// Whether a mission is the article's scenario (its Tables 2 and 3), whatever its name.
pub fn is_article_mission(m: &Mission) -> bool {
    uavmp_model::parse_mission("embedded", uavmp_model::PAPER_MISSION_JSON)
        .is_ok_and(|p| p.uavs == m.uavs && p.targets == m.targets && p.obstacles == m.obstacles)
}

/// The article's assignment (its Table 4): UAV1 → 5, 4; UAV2 → 1, 2; UAV3 → 3.
pub fn article_table4() -> Vec<(u32, Vec<u32>)> {
    vec![(1, vec![5, 4]), (2, vec![1, 2]), (3, vec![3])]
}
