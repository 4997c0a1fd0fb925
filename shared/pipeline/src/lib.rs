//! The three stages of uavmp composed in one process: the mission's edge graph (stage 1),
//! its assignment through a PROBLEM document (stage 2), each leg's GPM trajectory from its
//! initial guess (stage 3), and the documents the CLI and the services print.

pub mod assignment;
pub mod legs;
pub mod plan;
pub mod received;
pub mod refine;

pub use assignment::{CostTable, article_table4, assign, evaluate_routes, problem_document};
pub use legs::{LegOutput, LegRequest, run_leg_request};
pub use plan::{
    Assigned, GeodeticSamples, LegResult, MissionResult, PlanHead, PlanOptions, PlannedLeg,
    Timings, assign_mission, plan_head, plan_leg_edge, plan_mission, solve_planned_leg,
};
pub use received::{ReceivedCheck, check_received_leg};
pub use refine::{RefineRound, Refinement, plan_mission_refined};
