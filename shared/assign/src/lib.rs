//! Stage 2 of uavmp: task assignment as a multi-base multiple TSP (MBMTSP), minimising
//! `F = λ·Σ C_i + (1−λ)·max C_i` (docs/specification.md "Stage 2", the article's eq. (9)). The problem and
//! its objective live in [`problem`], the solvers apart from it: [`exact`] (small instances,
//! the test oracle) and [`heuristic`] (large ones); [`solve()`] picks one. [`problem_file`]
//! reads and writes the JSON PROBLEM format, [`tsplib`] loads the min-max mTSP benchmark.
//!
//! For a binary: `solve_problem_json(text)` (or `parse_problem` + `solve` +
//! `solution_output`) and print the returned [`SolutionOutput`] with serde_json.

pub mod exact;
pub mod heuristic;
pub mod problem;
pub mod problem_file;
pub mod solve;
pub mod tsplib;

pub use exact::{ExactError, ExactOptions, ExactSolution, solve_exact};
pub use heuristic::{HeuristicOptions, HeuristicResult, StopReason, solve_heuristic};
pub use problem::{Assignment, AssignmentError, Evaluation, Problem, ProblemError, UavCosts};
pub use problem_file::{
    ProblemFile, ProblemFileError, RouteOutput, SolutionOutput, parse_problem, solution_output,
    solve_problem_json,
};
pub use solve::{Method, Solution, SolveError, SolveOptions, solve};
