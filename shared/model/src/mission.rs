//! Mission files (docs/mission-format.md): UAVs with entry and exit states, targets with
//! detection states, hemispherical obstacles and optional aircraft types. Files speak
//! degrees; [`State::to_rad`] gives the radians the code works in.

use crate::aircraft::{Aircraft, AircraftOverrides};
use crate::geodetic::Origin;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A boundary state as files write it (docs/specification.md: compass course, pitch = flight-path angle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct State {
    pub x_m: f64,
    pub y_m: f64,
    pub h_m: f64,
    pub speed_mps: f64,
    pub course_deg: f64,
    #[serde(default)]
    pub pitch_deg: f64,
    #[serde(default)]
    pub roll_deg: f64,
}

/// The same state in radians, as the stages use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateRad {
    pub x: f64,
    pub y: f64,
    pub h: f64,
    pub v: f64,
    /// Compass course ψ: 0 = +y, growing clockwise.
    pub course: f64,
    /// Flight-path angle γ, positive climbing.
    pub pitch: f64,
    /// Roll μ, positive turning right.
    pub roll: f64,
}

impl State {
    pub fn to_rad(&self) -> StateRad {
        StateRad {
            x: self.x_m,
            y: self.y_m,
            h: self.h_m,
            v: self.speed_mps,
            course: self.course_deg.to_radians(),
            pitch: self.pitch_deg.to_radians(),
            roll: self.roll_deg.to_radians(),
        }
    }
}

impl StateRad {
    pub fn to_file(&self) -> State {
        State {
            x_m: self.x,
            y_m: self.y,
            h_m: self.h,
            speed_mps: self.v,
            course_deg: self.course.to_degrees(),
            pitch_deg: self.pitch.to_degrees(),
            roll_deg: self.roll.to_degrees(),
        }
    }
}

/// A hemisphere standing on the ground: every point P must keep ‖P − centre‖ ≥ radius.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    pub x_m: f64,
    pub y_m: f64,
    #[serde(default)]
    pub z_m: f64,
    pub radius_m: f64,
}

impl Obstacle {
    /// Distance from `p` (x, y, h) to the centre minus the radius: negative inside.
    pub fn clearance(&self, p: [f64; 3]) -> f64 {
        nalgebra::distance(&Point3::from(p), &Point3::new(self.x_m, self.y_m, self.z_m))
            - self.radius_m
    }

    /// Radius of the keep-out circle in the horizontal plane at altitude `h`; zero above the dome.
    pub fn keep_out_radius(&self, h: f64) -> f64 {
        let dz = h - self.z_m;
        let r2 = self.radius_m * self.radius_m - dz * dz;
        if r2 > 0.0 { r2.sqrt() } else { 0.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uav {
    pub id: u32,
    /// Name of an aircraft type in the mission's `aircraft` map; the specification's model when absent.
    #[serde(default = "default_aircraft_name")]
    pub aircraft: String,
    pub entry: State,
    pub exit: State,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    pub id: u32,
    pub state: State,
}

pub const DEFAULT_AIRCRAFT: &str = "default";

fn default_aircraft_name() -> String {
    DEFAULT_AIRCRAFT.to_string()
}

fn default_lambda() -> f64 {
    0.5
}

/// How stage 1 turns an edge into the cost the assignment optimises (docs/method.md
/// "Cost models").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostModel {
    /// The article's: CBC length / mean of the two boundary speeds.
    #[default]
    Article,
    /// The time of the fastest speed profile along CBC paths at the turns each speed allows,
    /// bounded below by the energy change (`uavmp_paths::flight_time`).
    FlightTime,
    /// The flight-time model with a correction fitted to flown t_f of the random study's legs,
    /// on legs like those (`uavmp_paths::calibrated`).
    Calibrated,
}

impl CostModel {
    pub fn is_article(&self) -> bool {
        *self == CostModel::Article
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    pub name: String,
    /// Weight of the sum in F = λ·ΣC_i + (1−λ)·max C_i.
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// Stage 1's edge cost.
    #[serde(default, skip_serializing_if = "CostModel::is_article")]
    pub cost_model: CostModel,
    /// Plan with the closed loop (docs/method.md "Closed-loop assignment"), at most this
    /// many rounds of assignment and optimisation; absent: stages 1–3 once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_rounds: Option<u32>,
    /// Where the plane lies on the Earth (docs/mission-format.md "Geodetic missions"); the
    /// mission is in local metres only when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Origin>,
    /// Aircraft types by name, each as overrides of the specification's model. The name "default"
    /// may be redefined; it is what UAVs without an `aircraft` field fly.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub aircraft: BTreeMap<String, AircraftOverrides>,
    pub uavs: Vec<Uav>,
    #[serde(default)]
    pub targets: Vec<Target>,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
}

impl Mission {
    /// The resolved model of an aircraft type (the specification's model plus the type's overrides).
    pub fn aircraft_type(&self, name: &str) -> Aircraft {
        match self.aircraft.get(name) {
            Some(o) => o.apply(&Aircraft::default()),
            None => Aircraft::default(),
        }
    }

    /// The distinct aircraft types the fleet flies, in first-use order.
    pub fn fleet_types(&self) -> Vec<String> {
        let mut types: Vec<String> = Vec::new();
        for u in &self.uavs {
            if !types.contains(&u.aircraft) {
                types.push(u.aircraft.clone());
            }
        }
        types
    }
}
