//! The mission's edge-cost graph (docs/specification.md stage 1): every entry→target, target→exit and
//! entry→exit edge per UAV, and every target→target edge per aircraft type, planned in
//! parallel; cost = estimated flight time: the article's length / mean of the two boundary
//! speeds, or the flight-time model's (crate::flight_time), as the mission chooses.

use crate::cbc::{NoPath, PlannedPath, plan};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt;
use uavmp_model::{Aircraft, CostModel, Mission, Obstacle, StateRad};

/// A node of the graph, named as in files: `entry:1`, `target:3`, `exit:2` (UAV or target id).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Node {
    Entry(u32),
    Target(u32),
    Exit(u32),
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Node::Entry(i) => write!(f, "entry:{i}"),
            Node::Target(i) => write!(f, "target:{i}"),
            Node::Exit(i) => write!(f, "exit:{i}"),
        }
    }
}

impl Serialize for Node {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One directed edge to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSpec {
    pub from: Node,
    pub to: Node,
    /// Aircraft type name.
    pub aircraft: String,
    pub from_state: StateRad,
    pub to_state: StateRad,
}

/// A planned edge.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    pub spec: EdgeSpec,
    /// The CBC path at stage 1's turn radius (the GPM guess is built from it).
    pub result: Result<PlannedPath, NoPath>,
    /// The flight-time model's estimate, when the mission asks for that model.
    pub flight_time_s: Option<f64>,
}

impl Edge {
    /// Estimated flight time (s): the flight-time model's if it ran, else the CBC length at
    /// the mean of the boundary speeds; `None` if infeasible.
    pub fn cost_s(&self) -> Option<f64> {
        let p = self.result.as_ref().ok()?;
        Some(self.flight_time_s.unwrap_or_else(|| {
            p.length_m() / (0.5 * (self.spec.from_state.v + self.spec.to_state.v))
        }))
    }
}

/// All edge specifications of a mission, in a fixed order: per UAV its entry→targets,
/// targets→exit and entry→exit, then target→target per aircraft type.
pub fn edge_specs(m: &Mission) -> Vec<EdgeSpec> {
    let mut out = Vec::new();
    for u in &m.uavs {
        let (entry, exit) = (u.entry.to_rad(), u.exit.to_rad());
        for t in &m.targets {
            out.push(EdgeSpec {
                from: Node::Entry(u.id),
                to: Node::Target(t.id),
                aircraft: u.aircraft.clone(),
                from_state: entry,
                to_state: t.state.to_rad(),
            });
        }
        for t in &m.targets {
            out.push(EdgeSpec {
                from: Node::Target(t.id),
                to: Node::Exit(u.id),
                aircraft: u.aircraft.clone(),
                from_state: t.state.to_rad(),
                to_state: exit,
            });
        }
        out.push(EdgeSpec {
            from: Node::Entry(u.id),
            to: Node::Exit(u.id),
            aircraft: u.aircraft.clone(),
            from_state: entry,
            to_state: exit,
        });
    }
    for ty in m.fleet_types() {
        for a in &m.targets {
            for b in &m.targets {
                if a.id != b.id {
                    out.push(EdgeSpec {
                        from: Node::Target(a.id),
                        to: Node::Target(b.id),
                        aircraft: ty.clone(),
                        from_state: a.state.to_rad(),
                        to_state: b.state.to_rad(),
                    });
                }
            }
        }
    }
    out
}

/// Plans one edge and costs it by `model`.
pub fn plan_edge(
    spec: &EdgeSpec,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
    model: CostModel,
) -> Edge {
    let result = plan(&spec.from_state, &spec.to_state, obstacles, aircraft);
    let flight_time_s = match (model, &result) {
        (CostModel::FlightTime, Ok(_)) => {
            crate::flight_time::flight_time(&spec.from_state, &spec.to_state, obstacles, aircraft)
                .ok()
                .map(|f| f.time_s)
        }
        (CostModel::Calibrated, Ok(p)) => crate::calibrated::calibrated_time(
            &spec.from_state,
            &spec.to_state,
            obstacles,
            aircraft,
            p.length_m(),
        )
        .ok(),
        _ => None,
    };
    Edge {
        spec: spec.clone(),
        result,
        flight_time_s,
    }
}

/// Plans every edge of a mission in parallel (rayon's global pool).
pub fn mission_graph(m: &Mission) -> Vec<Edge> {
    edge_specs(m)
        .par_iter()
        .map(|s| plan_edge(s, &m.obstacles, &m.aircraft_type(&s.aircraft), m.cost_model))
        .collect()
}

/// The EDGE record of `uavmp edges` / `uavmp path` (docs/cli.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeRecord {
    pub from: String,
    pub to: String,
    pub aircraft: String,
    pub feasible: bool,
    pub length_m: Option<f64>,
    pub cost_s: Option<f64>,
    pub horizontal_word: Option<String>,
    pub avoids_obstacles: bool,
    /// Helix turns added for a steep altitude change.
    pub extra_turns: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// [x, y, h] at most 100 m apart along the path, both ends included.
    pub samples: Vec<[f64; 3]>,
}

/// Largest spacing of `EdgeRecord::samples` along the path (m).
pub const SAMPLE_SPACING_M: f64 = 100.0;

impl Edge {
    pub fn record(&self) -> EdgeRecord {
        let (from, to) = (self.spec.from.to_string(), self.spec.to.to_string());
        match &self.result {
            Ok(p) => EdgeRecord {
                from,
                to,
                aircraft: self.spec.aircraft.clone(),
                feasible: true,
                length_m: Some(p.length_m()),
                cost_s: self.cost_s(),
                horizontal_word: Some(p.word.clone()),
                avoids_obstacles: p.avoids_obstacles,
                extra_turns: p.path.extra_turns,
                reason: None,
                samples: p
                    .path
                    .sample(SAMPLE_SPACING_M)
                    .iter()
                    .map(|q| q.p)
                    .collect(),
            },
            Err(e) => EdgeRecord {
                from,
                to,
                aircraft: self.spec.aircraft.clone(),
                feasible: false,
                length_m: None,
                cost_s: None,
                horizontal_word: None,
                avoids_obstacles: false,
                extra_turns: 0,
                reason: Some(e.reason.clone()),
                samples: Vec::new(),
            },
        }
    }
}
