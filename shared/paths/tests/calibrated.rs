//! The calibrated cost (uavmp_paths::calibrated): the flight-time estimate times exp(w·f)
//! inside the fitted domain, the flight-time estimate unchanged outside it, and the domain
//! holding the random study's legs it was fitted on.

use uavmp_model::{Aircraft, StateRad};
use uavmp_paths::calibrated::{WEIGHTS, calibrated_time, features};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::flight_time::flight_time;
use uavmp_paths::plan;

#[test]
fn the_study_s_legs_are_inside_the_domain_and_get_exp_w_dot_f() {
    let ac = Aircraft::default();
    // Another seed than the fit's: the domain must hold the study's kind of leg, not only
    // its draws (a leg a little beyond a fitted range keeps the flight-time estimate).
    let (mut inside, mut all) = (0, 0);
    for class in LegClass::ALL {
        for leg in random_legs(class, 3, 7, &ac) {
            all += 1;
            let p = plan(&leg.from, &leg.to, &leg.obstacles, &ac).unwrap();
            let ft = flight_time(&leg.from, &leg.to, &leg.obstacles, &ac)
                .unwrap()
                .time_s;
            let cal =
                calibrated_time(&leg.from, &leg.to, &leg.obstacles, &ac, p.length_m()).unwrap();
            let Some(f) = features(&leg.from, &leg.to, p.length_m()) else {
                assert_eq!(cal, ft);
                continue;
            };
            inside += 1;
            assert_eq!(f[0], 1.0);
            for a in &f[1..3] {
                assert!((0.0..=1.0).contains(a), "{f:?}");
            }
            let expected = ft * f.iter().zip(WEIGHTS).map(|(f, w)| f * w).sum::<f64>().exp();
            assert!(
                (cal - expected).abs() <= 1e-9 * expected,
                "{cal} vs {expected}"
            );
            // A correction, not a new model: with these weights and features in their ranges
            // w·f lies in [−0.21, 0.10], so the factor in [0.81, 1.11].
            assert!(
                (0.8..1.12).contains(&(cal / ft)),
                "{class:?}: {cal} vs {ft}"
            );
        }
    }
    assert!(inside * 10 >= all * 8, "{inside} of {all} inside");
}

#[test]
fn a_leg_unlike_the_fitted_ones_keeps_the_flight_time_estimate() {
    let ac = Aircraft::default();
    let state = |y: f64, h: f64| StateRad {
        x: 0.0,
        y,
        h,
        v: 250.0,
        course: 0.0,
        pitch: 0.0,
        roll: 0.0,
    };
    // A 10-km chord, then a 30-km chord with a 2-km climb: both outside the domain.
    for (from, to) in [
        (state(0.0, 4000.0), state(10_000.0, 4000.0)),
        (state(0.0, 4000.0), state(30_000.0, 6000.0)),
    ] {
        let p = plan(&from, &to, &[], &ac).unwrap();
        assert!(features(&from, &to, p.length_m()).is_none());
        let ft = flight_time(&from, &to, &[], &ac).unwrap().time_s;
        let cal = calibrated_time(&from, &to, &[], &ac, p.length_m()).unwrap();
        assert_eq!(cal, ft);
    }
    // Straight ahead at 30 km: inside, and the correction is exp(w₀ + w₅·(L − d)/L).
    let (from, to) = (state(0.0, 4000.0), state(30_000.0, 4000.0));
    let p = plan(&from, &to, &[], &ac).unwrap();
    let f = features(&from, &to, p.length_m()).unwrap();
    assert!(f[1].abs() < 1e-12 && f[2].abs() < 1e-12, "{f:?}");
    let ft = flight_time(&from, &to, &[], &ac).unwrap().time_s;
    let cal = calibrated_time(&from, &to, &[], &ac, p.length_m()).unwrap();
    let expected = ft * (WEIGHTS[0] + WEIGHTS[5] * f[5]).exp();
    assert!((cal - expected).abs() <= 1e-9 * expected);
}
