//! The MBMTSP instance (per-UAV asymmetric costs, forbidden edges) and the route set that
//! answers it, with the objective `F = λ·Σ C_i + (1−λ)·max C_i` (docs/specification.md "Stage 2", the
//! article's eq. (9)) recomputed from the routes alone, independently of any solver.

use thiserror::Error;

/// Costs of one UAV, in the order of the problem's targets. `None` = the edge is forbidden.
#[derive(Debug, Clone, PartialEq)]
pub struct UavCosts {
    pub entry_to_target: Vec<Option<f64>>,
    pub target_to_exit: Vec<Option<f64>>,
    pub entry_to_exit: Option<f64>,
    /// `target_to_target[j][k]` is the cost j → k; the diagonal is ignored.
    pub target_to_target: Vec<Vec<Option<f64>>>,
}

/// A malformed instance: `path` names the offending field (`uavs[1].target_to_exit[3]`).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{path}: {message}")]
pub struct ProblemError {
    pub path: String,
    pub message: String,
}

impl ProblemError {
    pub(crate) fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// A validated MBMTSP instance. Targets are `0..n_targets()`, UAVs `0..n_uavs()`.
///
/// Internally each UAV has a dense `(n+1)×(n+1)` matrix where node `n` is the UAV's base:
/// as a source it is the entry, as a destination the exit, so `d[n][n]` is entry → exit and
/// a route is a cycle through node `n`. Forbidden edges are `+∞`.
#[derive(Debug, Clone)]
pub struct Problem {
    lambda: f64,
    n: usize,
    dist: Vec<Vec<f64>>,
}

/// Route of every UAV: `routes[i]` is the ordered list of targets UAV `i` visits.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Assignment {
    pub routes: Vec<Vec<usize>>,
}

/// The objective of an assignment, recomputed from its routes.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub route_costs: Vec<f64>,
    pub sum: f64,
    pub max: f64,
    pub objective: f64,
}

/// Why a route set is not a valid answer to a problem.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AssignmentError {
    #[error("{got} routes for {expected} UAVs")]
    RouteCount { got: usize, expected: usize },
    #[error("UAV {uav}: target index {target} does not exist")]
    UnknownTarget { uav: usize, target: usize },
    #[error("target {target} is visited more than once")]
    Duplicate { target: usize },
    #[error("target {target} is not visited")]
    Missing { target: usize },
    #[error("UAV {uav}: its route uses a forbidden edge")]
    Forbidden { uav: usize },
}

fn check_cost(path: impl FnOnce() -> String, c: Option<f64>) -> Result<f64, ProblemError> {
    match c {
        None => Ok(f64::INFINITY),
        Some(v) if !v.is_finite() => Err(ProblemError::new(
            path(),
            format!("cost {v} is not finite (use null for a forbidden edge)"),
        )),
        Some(v) if v < 0.0 => Err(ProblemError::new(path(), format!("cost {v} is negative"))),
        Some(v) => Ok(v),
    }
}

impl Problem {
    /// Validates the instance. Paths in errors are as in the PROBLEM file (`lambda`,
    /// `uavs[i].field[j]`), so file and API errors read alike.
    pub fn new(lambda: f64, n_targets: usize, uavs: &[UavCosts]) -> Result<Self, ProblemError> {
        if !(0.0..=1.0).contains(&lambda) {
            return Err(ProblemError::new(
                "lambda",
                format!("{lambda} is outside [0, 1]"),
            ));
        }
        if uavs.is_empty() {
            return Err(ProblemError::new(
                "uavs",
                "the list is empty (need at least one UAV)",
            ));
        }
        let n = n_targets;
        let w = n + 1;
        let mut dist = Vec::with_capacity(uavs.len());
        for (i, u) in uavs.iter().enumerate() {
            let len_check = |field: &str, len: usize| {
                if len != n {
                    Err(ProblemError::new(
                        format!("uavs[{i}].{field}"),
                        format!("has {len} entries, expected {n} (one per target)"),
                    ))
                } else {
                    Ok(())
                }
            };
            len_check("entry_to_target", u.entry_to_target.len())?;
            len_check("target_to_exit", u.target_to_exit.len())?;
            len_check("target_to_target", u.target_to_target.len())?;
            let mut d = vec![f64::INFINITY; w * w];
            for (j, row) in u.target_to_target.iter().enumerate() {
                len_check(&format!("target_to_target[{j}]"), row.len())?;
                for (k, &c) in row.iter().enumerate() {
                    if j != k {
                        d[j * w + k] =
                            check_cost(|| format!("uavs[{i}].target_to_target[{j}][{k}]"), c)?;
                    }
                }
            }
            for j in 0..n {
                d[n * w + j] = check_cost(
                    || format!("uavs[{i}].entry_to_target[{j}]"),
                    u.entry_to_target[j],
                )?;
                d[j * w + n] = check_cost(
                    || format!("uavs[{i}].target_to_exit[{j}]"),
                    u.target_to_exit[j],
                )?;
            }
            d[n * w + n] = check_cost(|| format!("uavs[{i}].entry_to_exit"), u.entry_to_exit)?;
            dist.push(d);
        }
        let p = Self { lambda, n, dist };
        p.check_obviously_feasible()?;
        Ok(p)
    }

    /// Necessary conditions for a feasible assignment, checked up front so that the
    /// hopeless cases get a clear message instead of a failed search. Exact infeasibility
    /// beyond these is reported by the solvers.
    fn check_obviously_feasible(&self) -> Result<(), ProblemError> {
        let n = self.n;
        let base = n;
        for j in 0..n {
            let reachable = (0..self.n_uavs()).any(|u| {
                let inn = (0..=n).any(|a| a != j && self.cost(u, a, j).is_finite());
                let out = (0..=n).any(|b| b != j && self.cost(u, j, b).is_finite());
                inn && out
            });
            if !reachable {
                return Err(ProblemError::new(
                    format!("targets[{j}]"),
                    "no feasible assignment: no UAV can both reach and leave this target",
                ));
            }
        }
        for u in 0..self.n_uavs() {
            let starts = (0..=n).any(|b| self.cost(u, base, b).is_finite());
            let ends = (0..=n).any(|a| self.cost(u, a, base).is_finite());
            if !starts || !ends {
                return Err(ProblemError::new(
                    format!("uavs[{u}]"),
                    "no feasible assignment: this UAV can neither fly to its exit nor to or \
                     from any target",
                ));
            }
        }
        Ok(())
    }

    pub fn lambda(&self) -> f64 {
        self.lambda
    }
    pub fn n_targets(&self) -> usize {
        self.n
    }
    pub fn n_uavs(&self) -> usize {
        self.dist.len()
    }

    /// Cost of UAV `u` from node `a` to node `b`; node `n_targets()` is the base (entry
    /// when leaving, exit when arriving). `+∞` if forbidden.
    #[inline]
    pub fn cost(&self, u: usize, a: usize, b: usize) -> f64 {
        self.dist[u][a * (self.n + 1) + b]
    }

    /// The whole `(n+1)²` row-major matrix of UAV `u` (see [`Problem::cost`]).
    pub fn matrix(&self, u: usize) -> &[f64] {
        &self.dist[u]
    }

    /// Cost of UAV `u` flying `targets` in order from entry to exit (`+∞` if forbidden).
    /// Indices must be in range.
    pub fn route_cost(&self, u: usize, targets: &[usize]) -> f64 {
        let base = self.n;
        let mut prev = base;
        let mut c = 0.0;
        for &t in targets {
            c += self.cost(u, prev, t);
            prev = t;
        }
        c + self.cost(u, prev, base)
    }

    /// `F = λ·sum + (1−λ)·max`.
    pub fn combine(&self, sum: f64, max: f64) -> f64 {
        self.lambda * sum + (1.0 - self.lambda) * max
    }

    /// Checks that `a` visits every target exactly once with allowed edges, and computes
    /// its costs and objective from scratch.
    pub fn evaluate(&self, a: &Assignment) -> Result<Evaluation, AssignmentError> {
        if a.routes.len() != self.n_uavs() {
            return Err(AssignmentError::RouteCount {
                got: a.routes.len(),
                expected: self.n_uavs(),
            });
        }
        let mut seen = vec![false; self.n];
        for (u, r) in a.routes.iter().enumerate() {
            for &t in r {
                if t >= self.n {
                    return Err(AssignmentError::UnknownTarget { uav: u, target: t });
                }
                if seen[t] {
                    return Err(AssignmentError::Duplicate { target: t });
                }
                seen[t] = true;
            }
        }
        if let Some(t) = seen.iter().position(|s| !s) {
            return Err(AssignmentError::Missing { target: t });
        }
        let mut route_costs = Vec::with_capacity(a.routes.len());
        for (u, r) in a.routes.iter().enumerate() {
            let c = self.route_cost(u, r);
            if !c.is_finite() {
                return Err(AssignmentError::Forbidden { uav: u });
            }
            route_costs.push(c);
        }
        let sum: f64 = route_costs.iter().sum();
        let max = route_costs.iter().copied().fold(0.0, f64::max);
        Ok(Evaluation {
            objective: self.combine(sum, max),
            route_costs,
            sum,
            max,
        })
    }
}
