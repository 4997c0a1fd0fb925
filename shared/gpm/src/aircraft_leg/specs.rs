//! The article's mission as legs to fly (benchmarks and tests).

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
