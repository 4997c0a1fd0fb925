//! The PROBLEM file (JSON, docs/specification.md "Stage 2"): parsed and validated into a [`Problem`] with
//! errors that name the field path, solved, and written back with the caller's ids.
//! Input `{"lambda", "targets", "uavs": [{"id", "entry_to_target", "target_to_exit",
//! "entry_to_exit", "target_to_target"}], "time_limit_s"?, "seed"?}`, `null` = forbidden.

use crate::problem::{Problem, ProblemError, UavCosts};
use crate::solve::{Solution, SolveError, SolveOptions, solve};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use thiserror::Error;

pub const DEFAULT_TIME_LIMIT_S: f64 = 1.0;
pub const DEFAULT_SEED: u64 = 1;

fn default_time_limit() -> f64 {
    DEFAULT_TIME_LIMIT_S
}
fn default_seed() -> u64 {
    DEFAULT_SEED
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProblem {
    lambda: f64,
    targets: Vec<i64>,
    uavs: Vec<RawUav>,
    #[serde(default = "default_time_limit")]
    time_limit_s: f64,
    #[serde(default = "default_seed")]
    seed: u64,
}

// `deserialize_with` keeps serde from treating a missing Option field as null: a missing
// cost is an error, only an explicit null forbids the edge.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawUav {
    id: i64,
    entry_to_target: Vec<Option<f64>>,
    target_to_exit: Vec<Option<f64>>,
    #[serde(deserialize_with = "Option::deserialize")]
    entry_to_exit: Option<f64>,
    target_to_target: Vec<Vec<Option<f64>>>,
}

/// A parsed and validated PROBLEM file.
#[derive(Debug, Clone)]
pub struct ProblemFile {
    pub problem: Problem,
    /// The file's target ids; target index `j` of `problem` is `target_ids[j]`.
    pub target_ids: Vec<i64>,
    pub uav_ids: Vec<i64>,
    pub time_limit_s: f64,
    pub seed: u64,
}

impl ProblemFile {
    /// Solver options from the file (its seed and time limit, defaults otherwise).
    pub fn options(&self) -> SolveOptions {
        SolveOptions::new(self.time_limit_s, self.seed)
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProblemFileError {
    /// Not JSON, or a field of the wrong type, missing or unknown.
    #[error("{path}: {message}")]
    Format { path: String, message: String },
    /// Well-formed but invalid (lengths, ranges, duplicate ids, hopeless instance).
    #[error(transparent)]
    Invalid(#[from] ProblemError),
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// One route of the output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteOutput {
    pub uav: i64,
    pub targets: Vec<i64>,
    pub cost: f64,
}

/// The output document `{"routes", "sum", "max", "objective", "proven_optimal"}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolutionOutput {
    pub routes: Vec<RouteOutput>,
    pub sum: f64,
    pub max: f64,
    pub objective: f64,
    pub proven_optimal: bool,
}

fn check_ids(ids: &[i64], path: impl Fn(usize) -> String) -> Result<(), ProblemError> {
    let mut first: HashMap<i64, usize> = HashMap::new();
    for (i, &id) in ids.iter().enumerate() {
        if let Some(&j) = first.get(&id) {
            return Err(ProblemError::new(
                path(i),
                format!("duplicate id {id} (also at {})", path(j)),
            ));
        }
        first.insert(id, i);
    }
    Ok(())
}

/// Parses and validates a PROBLEM file; never panics on any input.
pub fn parse_problem(text: &str) -> Result<ProblemFile, ProblemFileError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let raw: RawProblem = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        ProblemFileError::Format {
            path: if path == "." {
                "(document)".into()
            } else {
                path
            },
            message: e.into_inner().to_string(),
        }
    })?;
    check_ids(&raw.targets, |i| format!("targets[{i}]"))?;
    let uav_ids: Vec<i64> = raw.uavs.iter().map(|u| u.id).collect();
    check_ids(&uav_ids, |i| format!("uavs[{i}].id"))?;
    if !raw.time_limit_s.is_finite() || raw.time_limit_s < 0.0 {
        return Err(ProblemError::new(
            "time_limit_s",
            format!(
                "{} is not a non-negative number of seconds",
                raw.time_limit_s
            ),
        )
        .into());
    }
    let uavs: Vec<UavCosts> = raw
        .uavs
        .into_iter()
        .map(|u| UavCosts {
            entry_to_target: u.entry_to_target,
            target_to_exit: u.target_to_exit,
            entry_to_exit: u.entry_to_exit,
            target_to_target: u.target_to_target,
        })
        .collect();
    let problem = Problem::new(raw.lambda, raw.targets.len(), &uavs).map_err(|mut e| {
        // Name the target by the file's id too.
        if let Some(j) = e
            .path
            .strip_prefix("targets[")
            .and_then(|r| r.strip_suffix(']'))
            .and_then(|j| j.parse::<usize>().ok())
            && let Some(id) = raw.targets.get(j)
        {
            e.message = format!("(id {id}) {}", e.message);
        }
        e
    })?;
    Ok(ProblemFile {
        problem,
        target_ids: raw.targets,
        uav_ids,
        time_limit_s: raw.time_limit_s,
        seed: raw.seed,
    })
}

/// The output document for `solution` of `file`, with the file's ids.
pub fn solution_output(file: &ProblemFile, solution: &Solution) -> SolutionOutput {
    let routes = solution
        .assignment
        .routes
        .iter()
        .enumerate()
        .map(|(u, r)| RouteOutput {
            uav: file.uav_ids[u],
            targets: r.iter().map(|&t| file.target_ids[t]).collect(),
            cost: solution.evaluation.route_costs[u],
        })
        .collect();
    SolutionOutput {
        routes,
        sum: solution.evaluation.sum,
        max: solution.evaluation.max,
        objective: solution.evaluation.objective,
        proven_optimal: solution.proven_optimal,
    }
}

/// Parse, validate, solve with the file's seed and time limit, and build the output.
pub fn solve_problem_json(text: &str) -> Result<SolutionOutput, ProblemFileError> {
    let file = parse_problem(text)?;
    let solution = solve(&file.problem, &file.options())?;
    Ok(solution_output(&file, &solution))
}
