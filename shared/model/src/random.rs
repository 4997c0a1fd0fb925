//! Seeded random missions shaped like the article's random study (its section 6.3, docs/specification.md):
//! UAV entries 3–6 km apart, targets 25–45 km from a neighbour and at least 25 km from all
//! others, hemispherical obstacles placed between targets. The same seed gives the same mission.

use crate::mission::{Mission, Obstacle, State, Target, Uav};
use nalgebra::{Point2, Vector2, distance};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// Shape of a random mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomMissionSpec {
    pub uavs: usize,
    pub targets: usize,
    pub obstacles: usize,
    pub seed: u64,
}

fn state(x: f64, y: f64, h: f64, v: f64, course_deg: f64) -> State {
    State {
        x_m: x,
        y_m: y,
        h_m: h,
        speed_mps: v,
        course_deg,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    }
}

/// A random mission; every state clears every obstacle by at least 1 km.
pub fn random_mission(spec: &RandomMissionSpec) -> Mission {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    // Targets: grow a cluster, each new one 25–45 km from a random earlier one and ≥ 25 km
    // from all.
    let mut pts: Vec<Point2<f64>> = vec![Point2::origin()];
    let mut guard = 0;
    while pts.len() < spec.targets && guard < 100_000 {
        guard += 1;
        let base = pts[rng.random_range(0..pts.len())];
        let r = rng.random_range(25_000.0..45_000.0);
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let p = base + Vector2::new(r * a.cos(), r * a.sin());
        if pts.iter().all(|q| distance(q, &p) >= 25_000.0) {
            pts.push(p);
        }
    }
    pts.truncate(spec.targets);
    let targets: Vec<Target> = pts
        .iter()
        .enumerate()
        .map(|(j, p)| Target {
            id: j as u32 + 1,
            state: state(
                p.x,
                p.y,
                rng.random_range(3500.0..4500.0),
                250.0,
                rng.random_range(0.0..360.0),
            ),
        })
        .collect();
    let (min_x, max_x) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        });
    let (min_y, max_y) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.y), b.max(p.y))
        });
    // Entries in a row south-west of the area, 3–6 km apart; exits north-east of it.
    let mut uavs = Vec::new();
    let mut x = min_x - 20_000.0;
    for i in 0..spec.uavs {
        let entry = state(
            x,
            min_y - 25_000.0,
            rng.random_range(4000.0..5000.0),
            240.0,
            rng.random_range(0.0..90.0),
        );
        let exit = state(
            max_x + 20_000.0 - (x - min_x + 20_000.0) * 0.2,
            max_y + 25_000.0,
            4000.0,
            240.0,
            rng.random_range(0.0..90.0),
        );
        uavs.push(Uav {
            id: i as u32 + 1,
            aircraft: crate::mission::DEFAULT_AIRCRAFT.into(),
            entry,
            exit,
        });
        x += rng.random_range(3000.0..6000.0);
    }
    // Obstacles between pairs of nearby targets, clear of every state by 1 km.
    let mut states: Vec<[f64; 3]> = targets
        .iter()
        .map(|t| [t.state.x_m, t.state.y_m, t.state.h_m])
        .collect();
    for u in &uavs {
        states.push([u.entry.x_m, u.entry.y_m, u.entry.h_m]);
        states.push([u.exit.x_m, u.exit.y_m, u.exit.h_m]);
    }
    let mut obstacles = Vec::new();
    let mut guard = 0;
    while obstacles.len() < spec.obstacles && pts.len() >= 2 && guard < 100_000 {
        guard += 1;
        let i = rng.random_range(0..pts.len());
        let j = rng.random_range(0..pts.len());
        let d = distance(&pts[i], &pts[j]);
        if i == j || d > 46_000.0 {
            continue;
        }
        let f = rng.random_range(0.35..0.65);
        let off = rng.random_range(-2000.0..2000.0);
        let ij = pts[j] - pts[i];
        let left = Vector2::new(-ij.y, ij.x) / d; // unit, left of i→j
        let c = pts[i] + ij * f + left * off;
        let o = Obstacle {
            x_m: c.x,
            y_m: c.y,
            z_m: 0.0,
            radius_m: rng.random_range(4500.0..6000.0),
        };
        if states.iter().all(|s| o.clearance(*s) > 1000.0) {
            obstacles.push(o);
        }
    }
    Mission {
        name: format!(
            "random-{}uav-{}tgt-seed{}",
            spec.uavs, spec.targets, spec.seed
        ),
        lambda: 0.5,
        cost_model: Default::default(),
        refine_rounds: None,
        origin: None,
        aircraft: BTreeMap::new(),
        uavs,
        targets,
        obstacles,
    }
}
