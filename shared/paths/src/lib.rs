//! Stage 1 of uavmp: CBC paths (SPEC.md "Stage 1"). Dubins arcs in the horizontal plane,
//! a vertical profile with bounded flight-path angle, an obstacle-avoiding B-spline middle
//! segment solved as convex SOCPs with Clarabel, and the mission's edge-cost graph.

pub mod dubins;
pub mod geom;
