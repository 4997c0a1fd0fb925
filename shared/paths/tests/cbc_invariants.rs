//! Invariants of planned paths on random cases (proptest, fixed seed via the default
//! config's deterministic runner): clearance, turn radius, flight-path angle, boundary
//! states, no kink, length ≥ distance; obstacle-free level edges equal the true Dubins
//! length; the article's mission is fully feasible.

use proptest::prelude::*;
use std::f64::consts::FRAC_PI_2;
use uavmp_model::{Aircraft, Obstacle, PAPER_MISSION_JSON, StateRad, parse_mission};
use uavmp_paths::geom::wrap_pi;
use uavmp_paths::{PlannedPath, mission_graph, plan};

fn state(x: f64, y: f64, h: f64, course_deg: f64, pitch_deg: f64) -> StateRad {
    StateRad {
        x,
        y,
        h,
        v: 250.0,
        course: course_deg.to_radians(),
        pitch: pitch_deg.to_radians(),
        roll: 0.0,
    }
}

/// Checks every invariant of a planned path on a dense resampling; returns a message on failure.
fn check_invariants(
    p: &PlannedPath,
    a: &StateRad,
    b: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
) -> Result<(), String> {
    let path = &p.path;
    let pts = path.sample(20.0);
    let first = pts.first().unwrap();
    let last = pts.last().unwrap();
    let pos_err = |q: [f64; 3], s: &StateRad| {
        ((q[0] - s.x).powi(2) + (q[1] - s.y).powi(2) + (q[2] - s.h).powi(2)).sqrt()
    };
    if pos_err(first.p, a) > 1e-6 || pos_err(last.p, b) > 1e-3 {
        return Err(format!("ends off: {:?} {:?}", first.p, last.p));
    }
    if wrap_pi(first.course - a.course).abs() > 1e-9 || wrap_pi(last.course - b.course).abs() > 1e-6
    {
        return Err(format!("end courses off: {} {}", first.course, last.course));
    }
    if (first.pitch - a.pitch).abs() > 1e-9 || (last.pitch - b.pitch).abs() > 1e-6 {
        return Err("end pitch off".into());
    }
    for o in obstacles {
        for q in &pts {
            if o.clearance(q.p) < 0.0 {
                return Err(format!("sample {:?} inside obstacle {:?}", q.p, o));
            }
        }
    }
    for w in pts.windows(2) {
        let ds = (w[1].p[0] - w[0].p[0]).hypot(w[1].p[1] - w[0].p[1]);
        let gamma = (w[1].p[2] - w[0].p[2]).atan2(ds);
        if gamma.abs() > ac.pitch_max_rad + 1e-6 {
            return Err(format!("flight-path angle {gamma}"));
        }
        // No kink: the course changes at most as fast as the turn radius allows.
        let dpsi = wrap_pi(w[1].course - w[0].course).abs();
        if dpsi > ds / ac.r_h_m * 1.01 + 1e-9 {
            return Err(format!(
                "course jumps by {dpsi} over {ds} m at {:?}",
                w[0].p
            ));
        }
    }
    for w in pts.windows(3) {
        // Circumradius of three consecutive horizontal points.
        let (p, q, r) = (
            [w[0].p[0], w[0].p[1]],
            [w[1].p[0], w[1].p[1]],
            [w[2].p[0], w[2].p[1]],
        );
        let a2 = ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])).abs();
        if a2 < 1e-9 {
            continue;
        }
        let d = |u: [f64; 2], v: [f64; 2]| (u[0] - v[0]).hypot(u[1] - v[1]);
        let radius = d(p, q) * d(q, r) * d(p, r) / (2.0 * a2);
        if radius < ac.r_h_m * 0.995 {
            return Err(format!("turn radius {radius} at {:?}", w[1].p));
        }
    }
    let straight = pos_err([a.x, a.y, a.h], b);
    if p.length_m() < straight - 1e-6 {
        return Err("shorter than the straight line".into());
    }
    let polyline: f64 = pts
        .windows(2)
        .map(|w| pos_err(w[0].p, &state(w[1].p[0], w[1].p[1], w[1].p[2], 0.0, 0.0)))
        .sum();
    if (polyline - p.length_m()).abs() > 1e-3 * p.length_m() {
        return Err(format!(
            "length {} but samples span {polyline}",
            p.length_m()
        ));
    }
    Ok(())
}

fn arb_case() -> impl Strategy<Value = (StateRad, StateRad, Vec<Obstacle>)> {
    (
        25_000.0..45_000.0f64,
        -180.0..180.0f64,
        -180.0..180.0f64,
        -180.0..180.0f64,
        3000.0..5000.0f64,
        3000.0..5000.0f64,
        -5.0..5.0f64,
        proptest::collection::vec((0.2..0.8f64, -4000.0..4000.0f64, 3500.0..6500.0f64), 0..3),
    )
        .prop_map(|(dist, bearing, c0, c1, h0, h1, pitch, obs)| {
            let (s, c) = bearing.to_radians().sin_cos();
            let a = state(0.0, 0.0, h0, c0, pitch);
            let b = state(dist * s, dist * c, h1, c1, -pitch);
            // Obstacles along the chord, offset sideways, never covering an end.
            let obstacles = obs
                .into_iter()
                .map(|(f, off, r)| Obstacle {
                    x_m: f * b.x + off * c,
                    y_m: f * b.y - off * s,
                    z_m: 0.0,
                    radius_m: r,
                })
                .filter(|o| {
                    o.clearance([a.x, a.y, a.h]) > 500.0 && o.clearance([b.x, b.y, b.h]) > 500.0
                })
                .collect();
            (a, b, obstacles)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, rng_seed: proptest::test_runner::RngSeed::Fixed(20261217), ..ProptestConfig::default() })]

    #[test]
    fn planned_paths_keep_every_invariant((a, b, obstacles) in arb_case()) {
        let ac = Aircraft::default();
        match plan(&a, &b, &obstacles, &ac) {
            Ok(p) => {
                if let Err(msg) = check_invariants(&p, &a, &b, &obstacles, &ac) {
                    prop_assert!(false, "{} ({}): {}", p.word, p.avoids_obstacles, msg);
                }
            }
            // Infeasible is allowed only with obstacles in the way.
            Err(e) => prop_assert!(!obstacles.is_empty(), "{e}"),
        }
    }

    /// The other turn direction of an obtuse end arc: planned only where there is one, its
    /// letters differ at every obtuse end, it keeps every invariant, and it is no shorter
    /// than stage 1's path (the shortest of all words).
    #[test]
    fn the_other_turn_direction_flips_every_obtuse_end((a, b, obstacles) in arb_case()) {
        let ac = Aircraft::default();
        let Ok(p) = plan(&a, &b, &obstacles, &ac) else { return Ok(()) };
        let obtuse = uavmp_paths::guess::end_arc_turns(&p).map(|t| t > FRAC_PI_2);
        let other = uavmp_paths::cbc::plan_other_turns(&a, &b, &obstacles, &ac, &p);
        if !obtuse[0] && !obtuse[1] {
            prop_assert!(other.is_none());
            return Ok(());
        }
        if let Some(o) = other {
            let (w, v): (Vec<char>, Vec<char>) = (p.word.chars().collect(), o.word.chars().collect());
            prop_assert!(!obtuse[0] || w[0] != v[0], "{} -> {}", p.word, o.word);
            prop_assert!(!obtuse[1] || w[2] != v[2], "{} -> {}", p.word, o.word);
            prop_assert!(o.length_m() >= p.length_m() - 1e-6);
            if let Err(msg) = check_invariants(&o, &a, &b, &obstacles, &ac) {
                prop_assert!(false, "{} ({}): {}", o.word, o.avoids_obstacles, msg);
            }
        }
    }

    #[test]
    fn steep_climbs_get_helix_turns(dh in 3000.0..7000.0f64, dist in 6000.0..20000.0f64, c in -180.0..180.0f64) {
        let ac = Aircraft::default();
        let a = state(0.0, 0.0, 2500.0, c, 0.0);
        let b = state(0.0, dist, 2500.0 + dh, c, 0.0);
        let p = plan(&a, &b, &[], &ac).unwrap();
        if let Err(msg) = check_invariants(&p, &a, &b, &[], &ac) {
            prop_assert!(false, "{}", msg);
        }
    }
}

#[test]
fn level_obstacle_free_edges_equal_the_true_dubins_length() {
    use dubins_paths::f64::{DubinsPath, PosRot};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let ac = Aircraft::default();
    for _ in 0..2000 {
        let h = rng.random_range(2500.0..9000.0);
        let a = state(
            rng.random_range(-50e3..50e3),
            rng.random_range(-50e3..50e3),
            h,
            rng.random_range(-180.0..180.0),
            0.0,
        );
        let b = state(
            rng.random_range(-50e3..50e3),
            rng.random_range(-50e3..50e3),
            h,
            rng.random_range(-180.0..180.0),
            0.0,
        );
        let p = plan(&a, &b, &[], &ac).unwrap();
        let q0 = PosRot::from_floats(a.x, a.y, FRAC_PI_2 - a.course);
        let q1 = PosRot::from_floats(b.x, b.y, FRAC_PI_2 - b.course);
        let truth = DubinsPath::shortest_from(q0, q1, ac.r_h_m)
            .unwrap()
            .length();
        assert!(
            (p.length_m() - truth).abs() <= 1e-6 * truth,
            "{} vs {truth}",
            p.length_m()
        );
        assert!(!p.avoids_obstacles);
    }
}

#[test]
fn every_edge_of_the_article_mission_is_feasible() {
    let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
    let edges = mission_graph(&m);
    assert_eq!(edges.len(), 53);
    for e in &edges {
        let ac = m.aircraft_type(&e.spec.aircraft);
        let p = e
            .result
            .as_ref()
            .unwrap_or_else(|err| panic!("{} → {}: {err}", e.spec.from, e.spec.to));
        check_invariants(p, &e.spec.from_state, &e.spec.to_state, &m.obstacles, &ac)
            .unwrap_or_else(|msg| panic!("{} → {} ({}): {msg}", e.spec.from, e.spec.to, p.word));
        assert!(e.cost_s().unwrap() > 0.0);
    }
    assert!(
        edges
            .iter()
            .any(|e| e.result.as_ref().unwrap().avoids_obstacles)
    );
}

#[test]
fn obstacles_in_the_middle_are_flown_around() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let ac = Aircraft::default();
    let (mut avoided, mut infeasible) = (0, 0);
    let n = 120;
    for _ in 0..n {
        let dist = rng.random_range(25e3..45e3);
        let bearing: f64 = rng.random_range(-180.0..180.0f64).to_radians();
        let (s, c) = bearing.sin_cos();
        let a = state(0.0, 0.0, 4000.0, rng.random_range(-180.0..180.0), 0.0);
        let b = state(
            dist * s,
            dist * c,
            4000.0,
            rng.random_range(-180.0..180.0),
            0.0,
        );
        let off = rng.random_range(-2000.0..2000.0);
        let obs = vec![Obstacle {
            x_m: 0.5 * b.x + off * c,
            y_m: 0.5 * b.y - off * s,
            z_m: 0.0,
            radius_m: rng.random_range(4500.0..6000.0),
        }];
        match plan(&a, &b, &obs, &ac) {
            Ok(p) => {
                check_invariants(&p, &a, &b, &obs, &ac)
                    .unwrap_or_else(|m| panic!("{}: {m}", p.word));
                if p.avoids_obstacles {
                    avoided += 1;
                    assert!(p.word.contains('B'));
                }
            }
            Err(_) => infeasible += 1,
        }
    }
    // A dome across the chord at 4 km always blocks the plain Dubins words that run straight
    // through it; the planner must find a way round on (nearly) every case.
    assert!(
        avoided > n / 2,
        "only {avoided} of {n} flew round with a B-spline"
    );
    assert!(infeasible <= n / 20, "{infeasible} of {n} infeasible");
}

#[test]
fn random_legs_of_every_class_are_of_that_class() {
    use uavmp_paths::classes::{LegClass, classify, random_legs};
    let ac = Aircraft::default();
    for class in LegClass::ALL {
        let legs = random_legs(class, 5, 42, &ac);
        assert_eq!(legs.len(), 5, "{}", class.name());
        for l in &legs {
            assert_eq!(classify(&l.cbc), class);
            assert_eq!(l.cbc.avoids_obstacles, class.with_obstacles());
            check_invariants(&l.cbc, &l.from, &l.to, &l.obstacles, &ac).unwrap();
        }
        // Same seed, same legs.
        let again = random_legs(class, 5, 42, &ac);
        assert!(
            legs.iter()
                .zip(&again)
                .all(|(a, b)| a.from == b.from && a.to == b.to)
        );
    }
}

#[test]
fn hard_legs_of_every_kind_are_of_that_kind() {
    use uavmp_paths::hard::{HardKind, hard_legs};
    let ac = Aircraft::default();
    for kind in HardKind::ALL {
        let legs = hard_legs(kind, 8, 42, &ac);
        assert_eq!(legs.len(), 8, "{}", kind.name());
        for l in &legs {
            let chord = (l.to.x - l.from.x).hypot(l.to.y - l.from.y);
            let dh = (l.to.h - l.from.h).abs();
            for s in [&l.from, &l.to] {
                assert!(s.h >= ac.h_min_m && s.h <= ac.h_max_m, "{}", kind.name());
                assert!(s.v >= ac.speed_min_mps && s.v <= ac.speed_max_mps);
            }
            match kind {
                HardKind::Short => assert!((300.0..10_000.0).contains(&chord) && dh <= 500.0),
                HardKind::Climb => assert!((10_000.0..40_000.0).contains(&chord) && dh >= 3000.0),
                HardKind::Helix => {
                    let d = chord.hypot(dh);
                    assert!((1000.0..5000.0).contains(&chord) && dh >= 3000.0);
                    assert!(l.cbc.as_ref().unwrap().length_m() >= 2.0 * d);
                }
                HardKind::NearDome => {
                    let gap = l.obstacles[0].clearance([l.to.x, l.to.y, l.to.h]);
                    assert!(
                        (100.0..1500.0 + 1e-6).contains(&gap),
                        "end {gap} m from the dome"
                    );
                    assert!(l.obstacles[0].clearance([l.from.x, l.from.y, l.from.h]) >= 1000.0);
                }
                HardKind::Loop => {
                    assert!(chord == 0.0 && dh == 0.0);
                    assert!(l.from != l.to);
                }
            }
            if let Some(p) = &l.cbc {
                check_invariants(p, &l.from, &l.to, &l.obstacles, &ac).unwrap();
            }
        }
        let again = hard_legs(kind, 8, 42, &ac);
        assert!(
            legs.iter()
                .zip(&again)
                .all(|(a, b)| a.from == b.from && a.to == b.to)
        );
    }
}

/// Back to the same point on the same course at another speed: one whole turn of r_h.
#[test]
fn a_change_of_speed_alone_flies_one_whole_turn() {
    let ac = Aircraft::default();
    let from = state(1000.0, -2000.0, 4000.0, 37.0, 0.0);
    let mut to = from;
    to.v = 200.0;
    let p = plan(&from, &to, &[], &ac).unwrap();
    let circle = std::f64::consts::TAU * ac.r_h_m;
    assert!(
        (p.length_m() - circle).abs() < 1e-6 * circle,
        "{} m",
        p.length_m()
    );
    check_invariants(&p, &from, &to, &[], &ac).unwrap();
}
