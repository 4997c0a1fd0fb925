//! Dubins paths: closed-form cases, every word ends at its goal pose, and the shortest
//! agrees with an independent implementation (the `dubins_paths` crate).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use uavmp_paths::dubins::{ALL_WORDS, all_paths, shortest, word_path};
use uavmp_paths::geom::{Pose2, wrap_pi};

const R: f64 = 3000.0;

fn reference_length(a: &Pose2, b: &Pose2, r: f64) -> f64 {
    use dubins_paths::f64::{DubinsPath, PosRot};
    // dubins_paths measures angles counter-clockwise from +x: θ = π/2 − ψ.
    let q0 = PosRot::from_floats(a.x, a.y, FRAC_PI_2 - a.course);
    let q1 = PosRot::from_floats(b.x, b.y, FRAC_PI_2 - b.course);
    DubinsPath::shortest_from(q0, q1, r).unwrap().length()
}

fn random_pose(rng: &mut ChaCha8Rng, span: f64) -> Pose2 {
    Pose2::new(
        rng.random_range(-span..span),
        rng.random_range(-span..span),
        rng.random_range(-PI..PI),
    )
}

#[test]
fn aligned_straight_flight_is_a_line() {
    let p = shortest(
        &Pose2::new(0.0, 0.0, 0.0),
        &Pose2::new(0.0, 25_000.0, 0.0),
        R,
    );
    assert!((p.length() - 25_000.0).abs() < 1e-6, "{}", p.length());
    assert!(p.lengths[0].abs() < 1e-6 && p.lengths[2].abs() < 1e-6);
    // Course 45°: along the diagonal.
    let c = 45f64.to_radians();
    let p = shortest(
        &Pose2::new(0.0, 0.0, c),
        &Pose2::new(10_000.0, 10_000.0, c),
        R,
    );
    assert!((p.length() - 10_000.0 * 2f64.sqrt()).abs() < 1e-6);
}

#[test]
fn classic_closed_form_cases() {
    // Quarter turn to the right: north to east on a circle of radius R.
    let p = shortest(&Pose2::new(0.0, 0.0, 0.0), &Pose2::new(R, R, FRAC_PI_2), R);
    assert!((p.length() - FRAC_PI_2 * R).abs() < 1e-6, "{:?}", p);
    // U-turn to the right and to the left: half circles.
    let p = shortest(&Pose2::new(0.0, 0.0, 0.0), &Pose2::new(2.0 * R, 0.0, PI), R);
    assert!((p.length() - PI * R).abs() < 1e-6);
    let p = shortest(
        &Pose2::new(0.0, 0.0, 0.0),
        &Pose2::new(-2.0 * R, 0.0, PI),
        R,
    );
    assert!((p.length() - PI * R).abs() < 1e-6);
    // Quarter turn then straight: north, then east along y = R for 10 km: πR/2 + 10 km.
    let p = shortest(
        &Pose2::new(0.0, 0.0, 0.0),
        &Pose2::new(R + 10_000.0, R, FRAC_PI_2),
        R,
    );
    assert!((p.length() - (FRAC_PI_2 * R + 10_000.0)).abs() < 1e-6);
    // Same pose: length 0.
    let p = shortest(&Pose2::new(5.0, 5.0, 1.0), &Pose2::new(5.0, 5.0, 1.0), R);
    assert!(p.length() < 1e-6);
    // Reversing on the spot needs a full loop-like CCC: 4 km right behind, facing back:
    // RLR/LRL exist only when close; the shortest must be ≥ πR (a half turn at least).
    let p = shortest(&Pose2::new(0.0, 0.0, 0.0), &Pose2::new(0.0, -1000.0, PI), R);
    assert!(p.length() >= PI * R);
}

#[test]
fn every_word_ends_at_its_goal() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut counted = [0usize; 6];
    for _ in 0..20_000 {
        let a = random_pose(&mut rng, 12_000.0);
        let b = random_pose(&mut rng, 12_000.0);
        for p in all_paths(&a, &b, R) {
            let e = p.pose_at(p.length());
            assert!(
                (e.x - b.x).hypot(e.y - b.y) < 1e-6 * (1.0 + p.length()),
                "{:?} {:?} {:?}",
                p.word,
                a,
                b
            );
            assert!(wrap_pi(e.course - b.course).abs() < 1e-9, "{:?}", p.word);
            assert!(p.lengths.iter().all(|&l| l >= 0.0));
            counted[ALL_WORDS.iter().position(|w| *w == p.word).unwrap()] += 1;
            assert_eq!(word_path(&a, &b, R, p.word).unwrap(), p);
        }
    }
    assert!(
        counted.iter().all(|&c| c > 100),
        "every word was exercised: {counted:?}"
    );
}

#[test]
fn shortest_matches_an_independent_implementation() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for k in 0..20_000 {
        let span = if k % 2 == 0 { 8_000.0 } else { 60_000.0 };
        let a = random_pose(&mut rng, span);
        let b = random_pose(&mut rng, span);
        let ours = shortest(&a, &b, R).length();
        let theirs = reference_length(&a, &b, R);
        assert!(
            (ours - theirs).abs() <= 1e-6 * theirs.max(1.0),
            "{a:?} {b:?}: {ours} vs {theirs}"
        );
    }
}
