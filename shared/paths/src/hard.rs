//! Hard legs the article's random study does not draw (docs/results.md "Hard legs"): short
//! chords with any course change, large climbs and descents, climbs too steep for the chord
//! (the CBC path loops), ends next to a dome, and loops back to the same point
//! with another course or speed. Seeded; each kind is drawn by rejection until its
//! definition holds, so a leg of a kind is one of that kind.

use crate::cbc::{PlannedPath, plan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use uavmp_model::{Aircraft, Obstacle, StateRad};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HardKind {
    /// Chord 0.3–10 km, any courses, altitude change within ±500 m, speeds 200–300 m/s.
    Short,
    /// Chord 10–40 km, altitude change 3–8 km up or down within the aircraft's range.
    Climb,
    /// Chord 1–5 km, altitude change 3–8 km, both courses within 5° of the chord's
    /// direction: too steep to fly along the chord, so the CBC path loops (a longer Dubins
    /// word or helix turns) and is at least twice the straight distance.
    Helix,
    /// Chord 5–20 km, the end 100–1500 m from the surface of a dome.
    NearDome,
    /// The same point at the end, with the course changed by 30–180° or the speed by
    /// 20–100 m/s (or both): a loop.
    Loop,
}

impl HardKind {
    pub const ALL: [HardKind; 5] = [
        HardKind::Short,
        HardKind::Climb,
        HardKind::Helix,
        HardKind::NearDome,
        HardKind::Loop,
    ];

    pub fn name(self) -> &'static str {
        match self {
            HardKind::Short => "SHORT",
            HardKind::Climb => "CLIMB",
            HardKind::Helix => "HELIX",
            HardKind::NearDome => "DOME",
            HardKind::Loop => "LOOP",
        }
    }
}

/// A hard leg with its CBC path, `None` where stage 1 found none.
#[derive(Debug, Clone)]
pub struct HardLeg {
    pub kind: HardKind,
    pub from: StateRad,
    pub to: StateRad,
    pub obstacles: Vec<Obstacle>,
    pub cbc: Option<PlannedPath>,
}

/// `n` legs of `kind` for the aircraft `ac`, deterministic for a seed. Fewer than `n` only if
/// the kind's definition is not met within 2000·n draws (with the default aircraft it is);
/// none for an aircraft that cannot fly above 200 m/s or has less than 2 km of altitude
/// range. Every drawn state lies within the aircraft's speed and altitude bounds.
pub fn hard_legs(kind: HardKind, n: usize, seed: u64, ac: &Aircraft) -> Vec<HardLeg> {
    if ac.speed_max_mps <= 200.0 || ac.h_max_m - ac.h_min_m <= 2000.0 {
        return Vec::new();
    }
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (kind as u64 + 101).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut out = Vec::with_capacity(n);
    let mut draws = 0;
    while out.len() < n && draws < 2000 * n {
        draws += 1;
        if let Some(leg) = draw(kind, &mut rng, ac) {
            out.push(leg);
        }
    }
    out
}

fn state(x: f64, y: f64, h: f64, v: f64, course: f64) -> StateRad {
    StateRad {
        x,
        y,
        h,
        v,
        course,
        pitch: 0.0,
        roll: 0.0,
    }
}

fn draw(kind: HardKind, rng: &mut ChaCha8Rng, ac: &Aircraft) -> Option<HardLeg> {
    let speed = |rng: &mut ChaCha8Rng| rng.random_range(200.0..ac.speed_max_mps.min(300.0));
    let course = |rng: &mut ChaCha8Rng| rng.random_range(-PI..PI);
    let (lo, hi) = (ac.h_min_m, ac.h_max_m);
    // A point `d` away from the origin in a random direction, and that direction (a course).
    let at_chord = |d: f64, rng: &mut ChaCha8Rng| {
        let b: f64 = rng.random_range(-PI..PI);
        (d * b.sin(), d * b.cos(), b)
    };
    let mut obstacles = Vec::new();
    let (from, to) = match kind {
        HardKind::Short => {
            let h0 = rng.random_range(lo + 1000.0..hi - 1000.0);
            let (x, y, _) = at_chord(rng.random_range(300.0..10_000.0), rng);
            let from = state(0.0, 0.0, h0, speed(rng), course(rng));
            let dh = rng.random_range(-500.0..500.0);
            (from, state(x, y, h0 + dh, speed(rng), course(rng)))
        }
        HardKind::Climb | HardKind::Helix => {
            let (d, dh) = if kind == HardKind::Climb {
                (
                    rng.random_range(10_000.0..40_000.0),
                    rng.random_range(3000.0..8000.0),
                )
            } else {
                (
                    rng.random_range(1000.0..5000.0),
                    rng.random_range(3000.0..8000.0),
                )
            };
            if dh >= hi - lo - 200.0 {
                return None;
            }
            let low = rng.random_range(lo + 100.0..hi - 100.0 - dh);
            let (h0, h1) = if rng.random_bool(0.5) {
                (low, low + dh)
            } else {
                (low + dh, low)
            };
            let (x, y, b) = at_chord(d, rng);
            // A helix is needed where the Dubins path is about the chord: both courses
            // near the chord's direction.
            let (c0, c1) = if kind == HardKind::Climb {
                (course(rng), course(rng))
            } else {
                let off = 5f64.to_radians();
                (
                    b + rng.random_range(-off..off),
                    b + rng.random_range(-off..off),
                )
            };
            (
                state(0.0, 0.0, h0, speed(rng), c0),
                state(x, y, h1, speed(rng), c1),
            )
        }
        HardKind::NearDome => {
            let h = rng.random_range(3000.0..6000.0);
            let (x, y, b) = at_chord(rng.random_range(5000.0..20_000.0), rng);
            let from = state(0.0, 0.0, h, speed(rng), course(rng));
            let to = state(x, y, h, speed(rng), course(rng));
            // A dome beside the end, on the far side from the start (within ±60° of the
            // chord's direction), whose surface is 100–1500 m from the end.
            let radius = rng.random_range(h + 1500.0..h + 6000.0);
            let gap = rng.random_range(100.0..1500.0);
            let dist = radius + gap;
            let horizontal = (dist * dist - h * h).sqrt();
            let away = b + rng.random_range(-PI / 3.0..PI / 3.0);
            let o = Obstacle {
                x_m: x + horizontal * away.sin(),
                y_m: y + horizontal * away.cos(),
                z_m: 0.0,
                radius_m: radius,
            };
            if o.clearance([from.x, from.y, from.h]) < 1000.0 {
                return None;
            }
            obstacles.push(o);
            (from, to)
        }
        HardKind::Loop => {
            let from = state(
                0.0,
                0.0,
                rng.random_range(3000.0..8000.0),
                speed(rng),
                course(rng),
            );
            let mut to = from;
            let (turn, slow) = match rng.random_range(0..3) {
                0 => (true, false),
                1 => (false, true),
                _ => (true, true),
            };
            if turn {
                let dc = rng.random_range(30f64.to_radians()..PI);
                to.course = from.course + if rng.random_bool(0.5) { dc } else { -dc };
            }
            if slow {
                let dv = rng.random_range(20.0..100.0);
                to.v = if from.v - dv >= ac.speed_min_mps {
                    from.v - dv
                } else {
                    from.v + dv
                };
                if to.v > ac.speed_max_mps {
                    return None;
                }
            }
            (from, to)
        }
    };
    let within = |s: &StateRad| {
        (ac.h_min_m..=ac.h_max_m).contains(&s.h)
            && (ac.speed_min_mps..=ac.speed_max_mps).contains(&s.v)
    };
    if !within(&from) || !within(&to) {
        return None;
    }
    let cbc = plan(&from, &to, &obstacles, ac).ok();
    if kind == HardKind::Helix {
        let d =
            ((to.x - from.x).powi(2) + (to.y - from.y).powi(2) + (to.h - from.h).powi(2)).sqrt();
        if cbc.as_ref().is_none_or(|p| p.length_m() < 2.0 * d) {
            return None;
        }
    }
    Some(HardLeg {
        kind,
        from,
        to,
        obstacles,
        cbc,
    })
}
