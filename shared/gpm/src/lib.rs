//! Stage 3 (docs/specification.md "Stage 3: GPM"): a generic Gauss pseudospectral transcription of
//! free-final-time optimal control problems on a multi-interval mesh, solved by an
//! interior-point method on the NLP (`ipm`) or SQP over Clarabel QPs (`sqp`, its fallback),
//! plus the aircraft leg problem, its initial guesses and its verification.

// Index loops mirror the formulas (D_kl X_l,i, Σ_k w_k f_k) and read better than iterator zips.
#![allow(clippy::needless_range_loop)]

mod active_set;
pub mod eigen;
pub mod flight_check;
pub mod flown;
pub mod ipm;
pub mod lg;
pub mod problem;
pub mod solution;
pub mod sqp;
mod supernodal;
pub mod transcription;
pub mod verify;

pub use problem::{Bound, OcpProblem, Scalar};
pub use solution::{GpmSolution, IntervalSolution, Trajectory};
pub use sqp::{Guess, SolveStats, SolveStatus, SqpSettings, solve};
pub use transcription::Mesh;
pub use verify::{IntegrationSettings, integrate};
pub mod aircraft_leg;
pub use aircraft_leg::{
    AircraftLeg, InitialGuess, LegOptions, LegSolution, LegSpec, LegSummary, LegVerification,
    article_legs, hand_made_hard_legs, solve_leg, solve_leg_si, straight_line_guess, verify_leg,
};
