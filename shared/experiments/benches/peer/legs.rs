//! The legs the peer bench solves and the starts (guesses, boundary states, domes) both sides take.

use super::*;

/// One start of a leg: the guess and the boundary states and domes it implies, as
/// `uavmp_gpm::solve_leg` sets them up.
pub(crate) struct Start {
    pub(crate) start: StateRad,
    pub(crate) end: StateRad,
    pub(crate) domes: Vec<Obstacle>,
    pub(crate) guess: uavmp_gpm::InitialGuess,
}

pub(crate) struct Leg {
    pub(crate) name: String,
    pub(crate) class: String,
    pub(crate) spec: LegSpec,
    pub(crate) starts: Vec<Start>,
}

/// The straight-line guesses `solve_leg_si` starts from: the short turn, and the other way
/// round too when the short one turns more than 135°.
pub(crate) fn starts_of(spec: &LegSpec) -> Vec<Start> {
    let (short, other) = end_course_candidates(&spec.start, &spec.end);
    let mut courses = vec![short];
    if (short - spec.start.course).abs() > 135f64.to_radians() {
        courses.push(other);
    }
    courses
        .into_iter()
        .map(|c| start_of(spec, straight_line_guess(&spec.start, &spec.end, c)))
        .collect()
}

/// The start `uavmp_gpm::solve_leg` makes of a guess: courses unwrapped to the guess's, the
/// domes near it.
pub(crate) fn start_of(spec: &LegSpec, guess: uavmp_gpm::InitialGuess) -> Start {
    let last = guess.states[guess.states.len() - 1];
    let mut end = spec.end;
    end.course = unwrap_course_near(spec.end.course, last[PSI]);
    let mut start = spec.start;
    start.course = unwrap_course_near(spec.start.course, guess.states[0][PSI]);
    Start {
        start,
        end,
        domes: domes_near(&spec.aircraft, &spec.obstacles, &guess.states),
        guess,
    }
}

/// A leg of a class (its name "CLASS:K") between two states, default aircraft.
pub(crate) fn seeded_leg(
    class: &str,
    k: usize,
    from: StateRad,
    to: StateRad,
    obstacles: Vec<Obstacle>,
) -> Leg {
    let spec = LegSpec {
        name: format!("{class}:{k}"),
        aircraft: Aircraft::default(),
        start: from,
        end: to,
        obstacles,
    };
    Leg {
        name: spec.name.clone(),
        class: class.into(),
        starts: starts_of(&spec),
        spec,
    }
}

pub(crate) fn named_leg(spec: LegSpec, class: &str) -> Leg {
    Leg {
        name: spec.name.clone(),
        class: class.into(),
        starts: starts_of(&spec),
        spec,
    }
}

pub(crate) fn legs_of(a: &Args) -> Vec<Leg> {
    let mut out = Vec::new();
    let ac = Aircraft::default();
    if a.legs == "hard" {
        out.extend(
            uavmp_gpm::hand_made_hard_legs()
                .into_iter()
                .map(|s| named_leg(s, "hard")),
        );
        for kind in HardKind::ALL {
            for (k, l) in hard_legs(kind, a.hard_per_kind, a.seed, &ac)
                .into_iter()
                .enumerate()
            {
                out.push(seeded_leg(kind.name(), k, l.from, l.to, l.obstacles));
            }
        }
        return out;
    }
    if a.legs != "random" {
        out.extend(article_legs().into_iter().map(|s| named_leg(s, "paper")));
    }
    if a.legs != "article" {
        for class in LegClass::ALL {
            for (k, l) in random_legs(class, a.per_class, a.seed, &ac)
                .into_iter()
                .enumerate()
            {
                out.push(seeded_leg(class.name(), k, l.from, l.to, l.obstacles));
            }
        }
    }
    out
}

pub(crate) fn problem(leg: &Leg, s: &Start, margin_m: f64) -> AircraftLeg {
    AircraftLeg {
        aircraft: leg.spec.aircraft,
        start: s.start,
        end: s.end,
        obstacles: s.domes.clone(),
        margin_m,
    }
}
