//! Stage 1 of uavmp: CBC paths (docs/specification.md "Stage 1"). Dubins arcs in the horizontal plane,
//! a vertical profile with bounded flight-path angle, an obstacle-avoiding B-spline middle
//! segment solved as convex SOCPs with Clarabel, and the mission's edge-cost graph.

pub mod bspline;
pub mod calibrated;
pub mod cbc;
pub mod classes;
pub mod dubins;
pub mod flight_time;
pub mod geom;
pub mod horizontal;
pub mod path3d;
pub mod socp_spline;
pub mod vertical;

pub use cbc::{NoPath, PlannedPath, plan};
pub mod graph;
pub mod guess;
pub mod hard;
pub use graph::{Edge, EdgeRecord, EdgeSpec, Node, edge_specs, mission_graph};
