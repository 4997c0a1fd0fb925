//! The calibrated cost (`"cost_model": "calibrated"`, docs/method.md "Cost models"): the
//! flight-time model's estimate (`flight_time`) times exp(w·f), a correction fitted by least
//! squares to ln(flown t_f / estimate) on the random study's converged CI legs (seed 1,
//! 200 per class; docs/results/random-flown), with the features
//! f = [1, a₀/π, a₁/π, (a₀/π)², (a₁/π)², (L − d)/L] — a₀ and a₁ the angles between the
//! course and the chord's bearing at the start and at the end, L the CBC path's length, d the
//! chord. It is applied only to legs like those it was fitted on (`DOMAIN`); any other leg
//! keeps the flight-time estimate. `cargo run --release -p uavmp-experiments --example
//! cost_fit -- --fit` fits w again and prints it with the held-out figures.

use crate::NoPath;
use crate::flight_time::flight_time;
use crate::geom::wrap_pi;
use uavmp_model::{Aircraft, Obstacle, StateRad};

/// w, as `cost_fit -- --fit` prints it (1,192 legs).
pub const WEIGHTS: [f64; 6] = [
    -0.0295048, 0.0460697, 0.0306467, 0.0299594, 0.0201245, -0.455106,
];

/// The fitted legs' ranges: chord (m), (L − d)/L and |Δh| (m); the correction applies inside.
pub const DOMAIN: Domain = Domain {
    chord_m: (25_000.0, 45_000.0),
    excess_max: 0.394,
    climb_max_m: 980.0,
};

pub struct Domain {
    pub chord_m: (f64, f64),
    pub excess_max: f64,
    pub climb_max_m: f64,
}

/// The features of a leg whose CBC path is `length_m` long; None outside `DOMAIN`.
pub fn features(from: &StateRad, to: &StateRad, length_m: f64) -> Option<[f64; 6]> {
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let chord = dx.hypot(dy);
    let excess = (length_m - chord) / length_m;
    let d = &DOMAIN;
    let inside = chord >= d.chord_m.0
        && chord <= d.chord_m.1
        && excess.is_finite()
        && excess <= d.excess_max
        && (to.h - from.h).abs() <= d.climb_max_m;
    if !inside {
        return None;
    }
    // Bearing in the course convention: 0 = +y, clockwise.
    let bearing = dx.atan2(dy);
    let a0 = wrap_pi(from.course - bearing).abs() / std::f64::consts::PI;
    let a1 = wrap_pi(to.course - bearing).abs() / std::f64::consts::PI;
    Some([1.0, a0, a1, a0 * a0, a1 * a1, excess])
}

/// A flight-time estimate `t` (s) corrected where the leg, whose CBC path is `cbc_length_m`
/// long, is inside `DOMAIN`.
pub fn calibrate(t: f64, from: &StateRad, to: &StateRad, cbc_length_m: f64) -> f64 {
    match features(from, to, cbc_length_m) {
        Some(f) => t * f.iter().zip(WEIGHTS).map(|(f, w)| f * w).sum::<f64>().exp(),
        None => t,
    }
}

/// The calibrated estimate (s) of a leg whose CBC path (`plan`) is `cbc_length_m` long.
pub fn calibrated_time(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
    cbc_length_m: f64,
) -> Result<f64, NoPath> {
    let t = flight_time(from, to, obstacles, ac)?.time_s;
    Ok(calibrate(t, from, to, cbc_length_m))
}
