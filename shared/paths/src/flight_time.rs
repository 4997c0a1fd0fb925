//! Stage 1's flight-time model (docs/method.md "Cost models"): what a leg will take when flown
//! the way the minimum-time optimum flies it, not its CBC length at the mean boundary speed.
//!
//! The leg is planned as a CBC path for each turn radius of a short list (the tightest turns
//! the aircraft can fly at a grid of speeds and the leg's mean altitude) and timed along it by
//! the time-optimal speed profile of a fixed path: full thrust forward from the entry speed,
//! idle thrust backward from the exit speed, capped where the path turns by the fastest speed
//! whose tightest turn is that tight. A speed change that does not fit in the path is flown
//! on extra loops (its time counts); a leg whose specific energy h + V²/2g must change faster
//! than full thrust or the drag of a hard turn allow takes that time instead. The estimate is
//! the fastest of the radii, each with the path whose obtuse end arcs turn the other way
//! (`cbc::plan_other_turns`) as a second candidate.

use crate::cbc::{NoPath, PlannedPath, plan, plan_other_turns};
use uavmp_model::aircraft::RHO0_KGPM3;
use uavmp_model::{Aircraft, Obstacle, StateRad, air_density};

/// Speeds (fractions of the way from V_min to V_max) whose tightest turns are the radii tried.
const SPEED_GRID: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];

/// Spacing (m) of the speed profile's points along the path.
const STEP_M: f64 = 100.0;

/// A leg's flight-time estimate and the path it was timed on.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightTime {
    pub time_s: f64,
    pub turn_radius_m: f64,
    pub path: PlannedPath,
}

/// Drag (N) at speed `v`, altitude `h` and load factor `n`.
fn drag_n(ac: &Aircraft, v: f64, h: f64, n: f64) -> f64 {
    let qs = 0.5 * air_density(h) * v * v * ac.wing_area_m2;
    let cl = n * ac.mass_kg * ac.gravity_mps2 / qs;
    qs * (ac.cd0 + ac.k_induced * cl * cl)
}

fn thrust_n(ac: &Aircraft, h: f64, throttle: f64) -> f64 {
    throttle * ac.thrust_max_n * air_density(h) / RHO0_KGPM3
}

/// Largest load factor at speed `v`, altitude `h`: lift at α_max (with thrust's normal share)
/// and the roll limit.
fn load_factor_max(ac: &Aircraft, v: f64, h: f64) -> f64 {
    let cl = ac.cl0 + ac.cl_alpha * ac.alpha_max_rad;
    let lift = 0.5 * air_density(h) * v * v * ac.wing_area_m2 * cl
        + thrust_n(ac, h, ac.throttle_max) * ac.alpha_max_rad.sin();
    (lift / (ac.mass_kg * ac.gravity_mps2)).min(1.0 / ac.roll_max_rad.cos())
}

/// Radius (m) of the tightest level turn at speed `v` and altitude `h`, V²/(g√(n²−1)).
pub fn turn_radius_at(ac: &Aircraft, v: f64, h: f64) -> f64 {
    let n = load_factor_max(ac, v, h);
    if n <= 1.0 {
        f64::INFINITY
    } else {
        v * v / (ac.gravity_mps2 * (n * n - 1.0).sqrt())
    }
}

/// The fastest speed in the aircraft's range whose tightest turn at `h` is no wider than
/// `radius` (V_min when none is).
fn speed_cap(ac: &Aircraft, radius: f64, h: f64) -> f64 {
    let (mut lo, mut hi) = (ac.speed_min_mps, ac.speed_max_mps);
    if turn_radius_at(ac, hi, h) <= radius {
        return hi;
    }
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if turn_radius_at(ac, mid, h) <= radius {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Time (s) of the fastest speed profile along `path` from speed `v0` to `v1`.
fn profile_time(ac: &Aircraft, path: &PlannedPath, v0: f64, v1: f64) -> f64 {
    let pts = path.path.sample(STEP_M);
    let n = pts.len();
    let (m, g) = (ac.mass_kg, ac.gravity_mps2);
    // Per interval: 3D length, altitude, sin γ, curvature of the course.
    let seg: Vec<(f64, f64, f64, f64)> = pts
        .windows(2)
        .map(|w| {
            let dh = w[1].s_h - w[0].s_h;
            let dz = w[1].p[2] - w[0].p[2];
            let ds = dh.hypot(dz).max(1e-9);
            let dpsi = (w[1].course - w[0].course + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            // The climb is left to the energy bound: the optimum climbs at its own pace.
            let _ = dz / ds;
            (
                ds,
                0.5 * (w[0].p[2] + w[1].p[2]),
                0.0,
                (dpsi / dh.max(1e-9)).abs(),
            )
        })
        .collect();
    let cap: Vec<f64> = seg
        .iter()
        .map(|&(_, h, _, k)| {
            if k > 1e-7 {
                speed_cap(ac, 1.0 / k, h)
            } else {
                ac.speed_max_mps
            }
        })
        .collect();
    // Node caps: the tighter of the two intervals; the ends keep their own speeds.
    let mut v = vec![0.0; n];
    for i in 0..n {
        let c = match (i.checked_sub(1), (i < n - 1).then_some(i)) {
            (Some(a), Some(b)) => cap[a].min(cap[b]),
            (Some(a), None) => cap[a],
            (None, Some(b)) => cap[b],
            (None, None) => ac.speed_max_mps,
        };
        v[i] = c;
    }
    v[0] = v0;
    // Forward: full thrust.
    for i in 0..n - 1 {
        let (ds, h, sg, k) = seg[i];
        let load = (1.0 + (v[i] * v[i] * k / g).powi(2)).sqrt();
        let a = (thrust_n(ac, h, ac.throttle_max) - drag_n(ac, v[i], h, load)) / m - g * sg;
        let next = (v[i] * v[i] + 2.0 * a * ds)
            .max(ac.speed_min_mps.powi(2))
            .sqrt();
        v[i + 1] = v[i + 1].min(next);
    }
    let reached = v[n - 1];
    // Backward: idle thrust down to the exit speed.
    v[n - 1] = v1.min(v[n - 1].max(v1));
    if v[n - 1] > reached {
        v[n - 1] = reached;
    }
    for i in (0..n - 1).rev() {
        let (ds, h, sg, k) = seg[i];
        let load = (1.0 + (v[i + 1] * v[i + 1] * k / g).powi(2)).sqrt();
        let d = drag_n(ac, v[i + 1], h, load) - thrust_n(ac, h, ac.throttle_min);
        let dec = d / m + g * sg;
        let prev = (v[i + 1] * v[i + 1] + 2.0 * dec.max(0.0) * ds).sqrt();
        v[i] = v[i].min(prev.max(ac.speed_min_mps));
    }
    let mut t: f64 = seg
        .iter()
        .enumerate()
        .map(|(i, s)| 2.0 * s.0 / (v[i] + v[i + 1]))
        .sum();
    // An exit speed the path is too short to reach: the rest of the speed change on loops.
    if reached < v1 {
        let h = pts[n - 1].p[2];
        let mut u = reached;
        while u < v1 {
            let a = (thrust_n(ac, h, ac.throttle_max) - drag_n(ac, u, h, 1.0)) / m;
            if a <= 1e-3 {
                // Too high to speed up in level flight: the energy bound covers the rest.
                break;
            }
            let du = (v1 - u).min(2.0);
            t += du / a;
            u += du;
        }
    }
    t
}

/// Time (s) to change the specific energy h + V²/2g from `from`'s to `to`'s: gained at the
/// best climb rate of full thrust, shed at the drag of the tightest roll-limited turn at
/// V_max with idle thrust, both integrated over altitude.
pub fn energy_time(ac: &Aircraft, from: &StateRad, to: &StateRad) -> f64 {
    let g = ac.gravity_mps2;
    let weight = ac.mass_kg * g;
    let de = (to.h - from.h) + (to.v * to.v - from.v * from.v) / (2.0 * g);
    const STEPS: usize = 20;
    let mut t = 0.0;
    for k in 0..STEPS {
        let h = from.h + (to.h - from.h) * (k as f64 + 0.5) / STEPS as f64;
        let rate = if de > 0.0 {
            (0..=10)
                .map(|j| {
                    let v =
                        ac.speed_min_mps + (ac.speed_max_mps - ac.speed_min_mps) * j as f64 / 10.0;
                    (thrust_n(ac, h, ac.throttle_max) - drag_n(ac, v, h, 1.0)) * v / weight
                })
                .fold(0.0, f64::max)
        } else {
            let v = ac.speed_max_mps;
            let n = 1.0 / ac.roll_max_rad.cos();
            (drag_n(ac, v, h, n) - thrust_n(ac, h, ac.throttle_min)) * v / weight
        };
        if rate <= 0.0 {
            return f64::INFINITY;
        }
        t += de.abs() / STEPS as f64 / rate;
    }
    t
}

/// The flight-time estimate of the leg `from → to`: the fastest over the radii tried. Errors
/// when no CBC path exists at any of them.
pub fn flight_time(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
) -> Result<FlightTime, NoPath> {
    let h = 0.5 * (from.h + to.h);
    let energy = energy_time(ac, from, to);
    let mut best: Option<FlightTime> = None;
    let mut last_err = None;
    for f in SPEED_GRID {
        let v = ac.speed_min_mps + f * (ac.speed_max_mps - ac.speed_min_mps);
        let r = turn_radius_at(ac, v, h);
        if !r.is_finite() {
            continue;
        }
        let mut at = *ac;
        at.r_h_m = r;
        let path = match plan(from, to, obstacles, &at) {
            Ok(p) => p,
            Err(e) => {
                last_err = Some(e);
                continue;
            }
        };
        // Where an end arc is obtuse the optimum often turns the other way there
        // (docs/method.md "Both turn directions"): that path is a candidate too.
        let other = plan_other_turns(from, to, obstacles, &at, &path);
        for path in std::iter::once(path).chain(other) {
            let t = profile_time(ac, &path, from.v, to.v).max(energy);
            if best.as_ref().is_none_or(|b| t < b.time_s) {
                best = Some(FlightTime {
                    time_s: t,
                    turn_radius_m: r,
                    path,
                });
            }
        }
    }
    best.ok_or_else(|| {
        last_err.unwrap_or(NoPath {
            reason: "the aircraft cannot turn at any speed".into(),
        })
    })
}
