//! The flight-time model (uavmp_paths::flight_time) against cases with known answers: a
//! straight leg at V_max, a straight speed change against an independent RK4 integration of
//! the aircraft's speed equation, and the bounds every estimate must respect.

use proptest::prelude::*;
use uavmp_model::{Aircraft, StateRad, air_density};
use uavmp_paths::flight_time::{energy_time, flight_time, turn_radius_at};

fn level(x: f64, y: f64, h: f64, v: f64, course_deg: f64) -> StateRad {
    StateRad {
        x,
        y,
        h,
        v,
        course: course_deg.to_radians(),
        pitch: 0.0,
        roll: 0.0,
    }
}

#[test]
fn straight_leg_at_top_speed_takes_its_length_over_v_max() {
    let ac = Aircraft::default();
    let (a, b) = (
        level(0.0, 0.0, 4000.0, 300.0, 0.0),
        level(0.0, 30e3, 4000.0, 300.0, 0.0),
    );
    let f = flight_time(&a, &b, &[], &ac).unwrap();
    assert!((f.time_s - 100.0).abs() < 1e-6, "{}", f.time_s);
}

/// Speed equation of level unaccelerated-lift flight, V̇ = (T − D)/m, by RK4 at 0.01 s:
/// time and distance from `v0` until `v1`.
fn rk4_speed_change(ac: &Aircraft, h: f64, v0: f64, v1: f64, throttle: f64) -> (f64, f64) {
    let rho = air_density(h);
    let f = |v: f64| {
        let qs = 0.5 * rho * v * v * ac.wing_area_m2;
        let cl = ac.mass_kg * ac.gravity_mps2 / qs;
        let drag = qs * (ac.cd0 + ac.k_induced * cl * cl);
        (throttle * ac.thrust_max_n * rho / 1.225 - drag) / ac.mass_kg
    };
    let (mut t, mut s, mut v) = (0.0, 0.0, v0);
    let dt = 0.01;
    while (v1 - v) * (v1 - v0) > 0.0 {
        let (k1, k2) = (f(v), f(v + 0.5 * dt * f(v)));
        let k3 = f(v + 0.5 * dt * k2);
        let k4 = f(v + dt * k3);
        let dv = dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        s += dt * (v + 0.5 * dv);
        v += dv;
        t += dt;
    }
    (t, s)
}

#[test]
fn straight_speed_changes_match_an_independent_integration() {
    let ac = Aircraft::default();
    let h = 4000.0;
    // Speed up from 200 m/s to V_max at full thrust, cruise, slow down to 200 m/s at idle.
    let (t_up, s_up) = rk4_speed_change(&ac, h, 200.0, 300.0, 1.0);
    let (t_down, s_down) = rk4_speed_change(&ac, h, 300.0, 200.0, 0.0);
    let length = 80e3;
    assert!(s_up + s_down < length);
    let expected = t_up + t_down + (length - s_up - s_down) / 300.0;
    let (a, b) = (
        level(0.0, 0.0, h, 200.0, 90.0),
        level(length, 0.0, h, 200.0, 90.0),
    );
    let f = flight_time(&a, &b, &[], &ac).unwrap();
    assert!(
        (f.time_s / expected - 1.0).abs() < 0.005,
        "{} vs {expected}",
        f.time_s
    );
}

#[test]
fn tightest_turn_grows_with_speed_past_the_lift_limit() {
    let ac = Aircraft::default();
    // Roll-limited (n = 2) at 300 m/s: V²/(g√3).
    let r = turn_radius_at(&ac, 300.0, 4000.0);
    assert!(
        (r - 300.0f64.powi(2) / (ac.gravity_mps2 * 3f64.sqrt())).abs() < 1e-6,
        "{r}"
    );
    assert!(turn_radius_at(&ac, 250.0, 4000.0) < r);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(20261217), ..ProptestConfig::default() })]

    /// No estimate beats the straight chord at V_max or the energy change at full thrust.
    #[test]
    fn estimates_respect_the_kinematic_and_energy_bounds(
        dist in 500.0..45_000.0f64, bearing in -180.0..180.0f64,
        c0 in -180.0..180.0f64, c1 in -180.0..180.0f64,
        h0 in 2500.0..8000.0f64, h1 in 2500.0..8000.0f64,
        v0 in 190.0..300.0f64, v1 in 190.0..300.0f64,
    ) {
        let ac = Aircraft::default();
        let (s, c) = bearing.to_radians().sin_cos();
        let a = level(0.0, 0.0, h0, v0, c0);
        let b = level(dist * s, dist * c, h1, v1, c1);
        if let Ok(f) = flight_time(&a, &b, &[], &ac) {
            let chord = (dist * dist + (h1 - h0).powi(2)).sqrt();
            prop_assert!(f.time_s.is_finite() && f.time_s > 0.0);
            prop_assert!(f.time_s >= chord / ac.speed_max_mps * (1.0 - 1e-9), "{} < chord", f.time_s);
            prop_assert!(f.time_s >= energy_time(&ac, &a, &b) * (1.0 - 1e-9));
        }
    }
}
