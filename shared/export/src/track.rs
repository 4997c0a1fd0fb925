//! A result document as the exports read it, checked field by field, and each UAV's
//! continuous trajectory: its legs' control histories integrated from their start states
//! (the trajectory's definition, docs/method.md "The flown trajectory") and sampled at any
//! rate on one mission clock.

use crate::ExportError;
use serde::Deserialize;
use uavmp_gpm::IntegrationSettings;
use uavmp_gpm::flown::{ControlHistory, fly};
use uavmp_model::{Mission, Origin, parse_mission};
use uavmp_pipeline::received::LegFile;

/// The fields of `result.json` the exports use.
#[derive(Debug, Deserialize)]
pub struct ResultFile {
    pub mission: String,
    /// The validated mission (plane coordinates and its `origin`).
    pub input: Option<serde_json::Value>,
    pub legs: Vec<LegFile>,
    pub all_legs_converged: bool,
}

/// One instant of a UAV's trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time since the mission's start (every UAV starts at its entry at 0).
    pub t_s: f64,
    /// Position of the leg in the UAV's route.
    pub leg: usize,
    /// `[x, y, h, V, γ, ψ, α, μ]` (plane metres, radians; ψ the plane's course).
    pub state: [f64; 8],
    /// `[α̇, μ̇, δ]` held from this instant.
    pub control: [f64; 3],
}

/// A route point the UAV must pass: its entry, each target, its exit.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    pub name: String,
    pub t_s: f64,
    /// `[x, y, h, V, γ, ψ]` of the mission's state (plane frame, radians).
    pub state: [f64; 6],
}

/// A UAV's whole mission.
#[derive(Debug, Clone)]
pub struct Track {
    pub uav: u32,
    pub samples: Vec<Sample>,
    /// Entry, targets in route order, exit.
    pub route: Vec<Waypoint>,
    /// Status of each leg, in route order.
    pub statuses: Vec<String>,
}

/// A result with its mission, ready to export.
#[derive(Debug, Clone)]
pub struct Plan {
    pub mission: Mission,
    pub origin: Origin,
    pub tracks: Vec<Track>,
    pub all_legs_converged: bool,
}

fn bad(path: impl Into<String>, message: impl Into<String>) -> ExportError {
    ExportError::Result {
        path: path.into(),
        message: message.into(),
    }
}

/// Checks a result document and flies each UAV's legs, sampled every `1/rate_hz` s (and at
/// every route point). `origin` places a mission that has none.
pub fn plan_of(
    doc: &ResultFile,
    origin: Option<Origin>,
    rate_hz: f64,
) -> Result<Plan, ExportError> {
    let input = doc.input.as_ref().ok_or_else(|| {
        bad(
            "input",
            "missing: the result was written by a uavmp older than `uavmp export` (plan it again)",
        )
    })?;
    let mission = parse_mission("result input", &input.to_string())
        .map_err(|e| bad("input", e.to_string()))?;
    let origin = match (mission.origin, origin) {
        (_, Some(o)) => o,
        (Some(o), None) => o,
        (None, None) => {
            return Err(ExportError::NoOrigin);
        }
    };
    if let Some((f, m)) = origin.problems().into_iter().next() {
        return Err(bad(format!("origin.{f}"), m));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 100.0) {
        return Err(ExportError::Rate(rate_hz));
    }
    let mut tracks = Vec::new();
    for u in &mission.uavs {
        let mut legs: Vec<(usize, &LegFile)> = doc
            .legs
            .iter()
            .enumerate()
            .filter(|(_, l)| l.uav == u.id)
            .collect();
        legs.sort_by_key(|(_, l)| l.index);
        if legs.is_empty() {
            return Err(bad("legs", format!("UAV {} has no legs", u.id)));
        }
        let aircraft = mission.aircraft_type(&u.aircraft);
        let mut samples = Vec::new();
        let state6 = |s: &uavmp_model::State| {
            let r = s.to_rad();
            [r.x, r.y, r.h, r.v, r.pitch, r.course]
        };
        let mut route = vec![Waypoint {
            name: format!("entry {}", u.id),
            t_s: 0.0,
            state: state6(&u.entry),
        }];
        let mut statuses = Vec::new();
        let mut t0 = 0.0;
        for (k, (i, leg)) in legs.iter().enumerate() {
            let path = format!("legs[{i}]");
            if leg.index != k {
                return Err(bad(
                    format!("{path}.index"),
                    format!(
                        "{} where {k} was expected (UAV {}'s legs must be 0, 1, ...)",
                        leg.index, u.id
                    ),
                ));
            }
            let (history, x0) = checked_leg(&path, leg)?;
            let t_f = leg.trajectory.t_f_s;
            let last = k + 1 == legs.len();
            let mut grid: Vec<f64> = Vec::new();
            let mut n = (t0 * rate_hz).ceil() as u64;
            loop {
                let t = n as f64 / rate_hz - t0;
                if t >= t_f - 1e-9 {
                    break;
                }
                grid.push(t.max(0.0));
                n += 1;
            }
            grid.push(t_f);
            grid.dedup();
            let flown = fly(
                |x, u, dx| {
                    let s: [f64; 8] = x.try_into().expect("8 states");
                    let c: [f64; 3] = u.try_into().expect("3 controls");
                    dx.copy_from_slice(&aircraft.state_derivative(&s, &c));
                },
                &history,
                &x0,
                &grid,
                &IntegrationSettings::default(),
            );
            for (j, (t, x)) in flown.t.iter().zip(&flown.x).enumerate() {
                // A leg's end is the next leg's start: keep it once, but for the last leg.
                if j + 1 == flown.t.len() && !last {
                    continue;
                }
                let state: [f64; 8] = x.as_slice().try_into().expect("8 states");
                if state.iter().any(|v| !v.is_finite()) {
                    return Err(bad(
                        format!("{path}.trajectory.control_history"),
                        format!("integrating it diverges at t = {t:.3} s"),
                    ));
                }
                let c = history.at(*t);
                samples.push(Sample {
                    t_s: t0 + t,
                    leg: k,
                    state,
                    control: [c[0], c[1], c[2]],
                });
            }
            t0 += t_f;
            let to = if last {
                u.exit
            } else {
                let id: u32 = leg
                    .to
                    .strip_prefix("target:")
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| {
                        bad(
                            format!("{path}.to"),
                            format!("{:?} is not a target (target:<id>)", leg.to),
                        )
                    })?;
                mission
                    .targets
                    .iter()
                    .find(|t| t.id == id)
                    .ok_or_else(|| {
                        bad(
                            format!("{path}.to"),
                            format!("target {id} is not in the mission"),
                        )
                    })?
                    .state
            };
            route.push(Waypoint {
                name: if last {
                    format!("exit {}", u.id)
                } else {
                    leg.to.replace(':', " ")
                },
                t_s: t0,
                state: state6(&to),
            });
            statuses.push(leg.trajectory.status.clone());
        }
        tracks.push(Track {
            uav: u.id,
            samples,
            route,
            statuses,
        });
    }
    Ok(Plan {
        mission,
        origin,
        tracks,
        all_legs_converged: doc.all_legs_converged,
    })
}

/// The leg's control history and start state, after checking their shapes and values.
fn checked_leg(path: &str, leg: &LegFile) -> Result<(ControlHistory, Vec<f64>), ExportError> {
    leg.trajectory
        .flight()
        .map_err(|(part, m)| bad(format!("{path}.trajectory.{part}"), m))
}
