//! The mission model shared by every stage: aircraft parameters and dynamics (docs/specification.md),
//! boundary states, obstacles, mission and request files and their validation.
//! This crate depends on no other crate of the project.

pub mod aircraft;
pub mod geodetic;
pub mod mission;
pub mod random;
pub mod request;
pub mod validate;

pub use aircraft::{Aircraft, AircraftOverrides, CONTROL_NAMES, STATE_NAMES, air_density};
pub use geodetic::{AltitudeReference, Geodetic, Origin};
pub use mission::{CostModel, Mission, Obstacle, State, StateRad, Target, Uav};
pub use request::PathRequest;
pub use validate::{
    InputError, Problem, load_mission, parse_json, parse_mission, read_json_file, read_text_file,
};

/// The article's scenario (its Tables 2 and 3), the file `missions/paper-3uav-5tgt.json`.
pub const PAPER_MISSION_JSON: &str = include_str!("../../../missions/paper-3uav-5tgt.json");
