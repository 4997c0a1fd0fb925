//! The six scenario classes of the article's random study (its section 6.3, docs/specification.md):
//! BANO, OONO, TONO — both end arcs acute, one obtuse, two obtuse, no obstacle — and BAWO,
//! OOWO, TOWO, the same with a dome between the points. An end arc is the turn of the CBC
//! path at that end; acute when it turns less than 90°. Seeded random legs of each class.

use crate::cbc::{PlannedPath, plan};
use crate::guess::end_arc_turns;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use uavmp_model::{Aircraft, Obstacle, StateRad};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LegClass {
    Bano,
    Oono,
    Tono,
    Bawo,
    Oowo,
    Towo,
}

impl LegClass {
    pub const ALL: [LegClass; 6] = [
        LegClass::Bano,
        LegClass::Oono,
        LegClass::Tono,
        LegClass::Bawo,
        LegClass::Oowo,
        LegClass::Towo,
    ];

    pub fn name(self) -> &'static str {
        match self {
            LegClass::Bano => "BANO",
            LegClass::Oono => "OONO",
            LegClass::Tono => "TONO",
            LegClass::Bawo => "BAWO",
            LegClass::Oowo => "OOWO",
            LegClass::Towo => "TOWO",
        }
    }

    pub fn with_obstacles(self) -> bool {
        matches!(self, LegClass::Bawo | LegClass::Oowo | LegClass::Towo)
    }

    pub fn obtuse_arcs(self) -> usize {
        match self {
            LegClass::Bano | LegClass::Bawo => 0,
            LegClass::Oono | LegClass::Oowo => 1,
            LegClass::Tono | LegClass::Towo => 2,
        }
    }
}

/// The class of a planned path.
pub fn classify(p: &PlannedPath) -> LegClass {
    let obtuse = end_arc_turns(p).iter().filter(|&&a| a > FRAC_PI_2).count();
    match (p.avoids_obstacles, obtuse) {
        (false, 0) => LegClass::Bano,
        (false, 1) => LegClass::Oono,
        (false, _) => LegClass::Tono,
        (true, 0) => LegClass::Bawo,
        (true, 1) => LegClass::Oowo,
        (true, _) => LegClass::Towo,
    }
}

/// A random leg with its CBC path.
#[derive(Debug, Clone)]
pub struct RandomLeg {
    pub class: LegClass,
    pub from: StateRad,
    pub to: StateRad,
    pub obstacles: Vec<Obstacle>,
    pub cbc: PlannedPath,
}

/// `n` legs of `class`: end points 25–45 km apart, courses uniform, altitudes 3.5–4.5 km,
/// 250 m/s; with obstacles, one dome of 4.5–6 km radius near the middle of the chord that
/// the CBC path has to fly round. Drawn by rejection, deterministic for a seed; fewer than
/// `n` only if the class is not met within 2000·n draws.
pub fn random_legs(class: LegClass, n: usize, seed: u64, ac: &Aircraft) -> Vec<RandomLeg> {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (class as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut out = Vec::with_capacity(n);
    let mut draws = 0;
    while out.len() < n && draws < 2000 * n {
        draws += 1;
        let d = rng.random_range(25e3..45e3);
        let b: f64 = rng.random_range(-PI..PI);
        let mk = |x: f64, y: f64, rng: &mut ChaCha8Rng| StateRad {
            x,
            y,
            h: rng.random_range(3500.0..4500.0),
            v: 250.0,
            course: rng.random_range(-PI..PI),
            pitch: 0.0,
            roll: 0.0,
        };
        let from = mk(0.0, 0.0, &mut rng);
        let to = mk(d * b.sin(), d * b.cos(), &mut rng);
        let mut obstacles = Vec::new();
        if class.with_obstacles() {
            let f = rng.random_range(0.4..0.6);
            let off = rng.random_range(-2000.0..2000.0);
            let o = Obstacle {
                x_m: f * to.x + off * b.cos(),
                y_m: f * to.y - off * b.sin(),
                z_m: 0.0,
                radius_m: rng.random_range(4500.0..6000.0),
            };
            if o.clearance([from.x, from.y, from.h]) < 1000.0
                || o.clearance([to.x, to.y, to.h]) < 1000.0
            {
                continue;
            }
            obstacles.push(o);
        }
        let Ok(cbc) = plan(&from, &to, &obstacles, ac) else {
            continue;
        };
        if classify(&cbc) == class {
            out.push(RandomLeg {
                class,
                from,
                to,
                obstacles,
                cbc,
            });
        }
    }
    out
}
