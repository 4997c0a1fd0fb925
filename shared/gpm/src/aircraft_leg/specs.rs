//! Legs to fly for benchmarks and tests: the article's mission, and hard legs it does not
//! draw.

use super::*;

/// A leg to fly: named boundary states, the aircraft and the obstacles.
#[derive(Debug, Clone)]
pub struct LegSpec {
    pub name: String,
    pub aircraft: Aircraft,
    pub start: StateRad,
    pub end: StateRad,
    pub obstacles: Vec<Obstacle>,
}

/// The 8 legs of the article's mission under its Table 4 assignment (UAV1: 5, 4;
/// UAV2: 1, 2; UAV3: 3), entry → targets → exit.
pub fn article_legs() -> Vec<LegSpec> {
    let m = uavmp_model::parse_mission("paper-3uav-5tgt.json", uavmp_model::PAPER_MISSION_JSON)
        .expect("the shipped article mission is valid");
    let routes: [(u32, &[u32]); 3] = [(1, &[5, 4]), (2, &[1, 2]), (3, &[3])];
    let mut legs = Vec::new();
    for (uav, targets) in routes {
        let u = m.uavs.iter().find(|u| u.id == uav).expect("UAV in mission");
        let ac = m.aircraft_type(&u.aircraft);
        let mut stops = vec![(format!("entry{uav}"), u.entry.to_rad())];
        for t in targets {
            let tg = m
                .targets
                .iter()
                .find(|x| x.id == *t)
                .expect("target in mission");
            stops.push((format!("T{t}"), tg.state.to_rad()));
        }
        stops.push((format!("exit{uav}"), u.exit.to_rad()));
        for w in stops.windows(2) {
            legs.push(LegSpec {
                name: format!("UAV{uav} {}→{}", w[0].0, w[1].0),
                aircraft: ac,
                start: w[0].1,
                end: w[1].1,
                obstacles: m.obstacles.clone(),
            });
        }
    }
    legs
}

/// Hard legs the article's random study does not draw, no domes, the default aircraft at
/// 250 m/s, level: a 500-m turn-back, a 7000-m climb within 2 km, a 4000-m climb with a
/// turn-back within 1.5 km (docs/benchmarks.md "Hard legs").
pub fn hand_made_hard_legs() -> Vec<LegSpec> {
    let s = |x: f64, y: f64, h: f64, course_deg: f64| {
        uavmp_model::State {
            x_m: x,
            y_m: y,
            h_m: h,
            speed_mps: 250.0,
            course_deg,
            pitch_deg: 0.0,
            roll_deg: 0.0,
        }
        .to_rad()
    };
    [
        (
            "turn-back 500 m",
            s(20_000.0, 20_000.0, 4000.0, 0.0),
            s(20_500.0, 20_000.0, 4000.0, 180.0),
        ),
        (
            "climb 7000 m in 2 km",
            s(0.0, 0.0, 2000.0, 0.0),
            s(0.0, 2000.0, 9000.0, 0.0),
        ),
        (
            "climb 4000 m, turn-back",
            s(0.0, 0.0, 2000.0, 0.0),
            s(0.0, 1500.0, 6000.0, 180.0),
        ),
    ]
    .into_iter()
    .map(|(name, start, end)| LegSpec {
        name: name.into(),
        aircraft: Aircraft::default(),
        start,
        end,
        obstacles: Vec::new(),
    })
    .collect()
}
