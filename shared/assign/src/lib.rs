//! Stage 2 of uavmp: task assignment as a multi-base multiple TSP (MBMTSP), minimising
//! `F = λ·Σ C_i + (1−λ)·max C_i` (SPEC "Stage 2"). The problem and its objective live in
//! [`problem`], solvers apart from it: [`exact`] (small instances, the oracle) and
//! [`heuristic`] (large ones); [`solve`] picks one. [`problem_file`] reads and writes the
//! JSON PROBLEM format, [`tsplib`] loads the min-max mTSP benchmark instances.

pub mod exact;
pub mod problem;

pub use exact::{ExactError, ExactOptions, ExactSolution, solve_exact};
pub use problem::{Assignment, AssignmentError, Evaluation, Problem, ProblemError, UavCosts};
pub mod heuristic;
pub use heuristic::{HeuristicOptions, HeuristicResult, StopReason, solve_heuristic};
pub mod solve;
pub use solve::{Method, Solution, SolveError, SolveOptions, solve};
pub mod problem_file;
pub use problem_file::{
    ProblemFile, ProblemFileError, RouteOutput, SolutionOutput, parse_problem, solution_output,
    solve_problem_json,
};
pub mod tsplib;
