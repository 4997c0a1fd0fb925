//! Single-edge requests (`uavmp path`): two boundary states, obstacles and optional
//! aircraft overrides, validated like a mission.

use crate::aircraft::{Aircraft, AircraftOverrides, aircraft_problems};
use crate::mission::{Mission, Obstacle, State, Target, Uav};
use crate::validate::{InputError, Problem, parse_json, validate_mission};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathRequest {
    pub from: State,
    pub to: State,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    #[serde(default)]
    pub aircraft: AircraftOverrides,
}

impl PathRequest {
    pub fn aircraft(&self) -> Aircraft {
        self.aircraft.apply(&Aircraft::default())
    }

    /// Parses and validates request text: the same checks as a mission, with field paths
    /// `from`, `to`, `obstacles[k]` and `aircraft.*`.
    pub fn parse(source_name: &str, text: &str) -> Result<Self, InputError> {
        let req: PathRequest = parse_json(source_name, text)?;
        req.validate(source_name)?;
        Ok(req)
    }

    pub fn validate(&self, source_name: &str) -> Result<(), InputError> {
        let mut problems: Vec<Problem> = aircraft_problems(&self.aircraft())
            .into_iter()
            .map(|(f, m)| Problem {
                path: format!("aircraft.{f}"),
                message: m,
            })
            .collect();
        if problems.is_empty() {
            // Reuse the mission checks through an equivalent one-UAV mission, then rename paths.
            let mut aircraft = BTreeMap::new();
            aircraft.insert("request".to_string(), self.aircraft.clone());
            let m = Mission {
                name: "request".into(),
                lambda: 0.5,
                cost_model: Default::default(),
                refine_rounds: None,
                origin: None,
                aircraft,
                uavs: vec![Uav {
                    id: 0,
                    aircraft: "request".into(),
                    entry: self.from,
                    exit: self.to,
                }],
                targets: Vec::<Target>::new(),
                obstacles: self.obstacles.clone(),
            };
            if let Err(e) = validate_mission(source_name, &m) {
                // The request's own names, in paths and in messages that name a field.
                let own = |t: &str| {
                    t.replace("uavs[0].entry", "from")
                        .replace("uavs[0].exit", "to")
                        .replace("aircraft.request.", "aircraft.")
                };
                problems.extend(e.problems.into_iter().map(|p| Problem {
                    path: own(&p.path),
                    message: own(&p.message),
                }));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(InputError {
                source_name: source_name.to_string(),
                problems,
            })
        }
    }
}
