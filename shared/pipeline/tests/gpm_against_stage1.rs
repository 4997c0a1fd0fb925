//! Stage 3 checked against stage 1: minimum-time flight of a unit-speed vehicle with turn
//! rate |ω| ≤ 1/r is the shortest Dubins path, so the generic GPM solver's t_f must equal the
//! Dubins length of `uavmp_paths::dubins` on random pose pairs.

use rand::{Rng, SeedableRng};
use std::f64::consts::{FRAC_PI_2, PI};
use uavmp_gpm::{Bound, Guess, Mesh, OcpProblem, Scalar, SqpSettings, solve};
use uavmp_paths::dubins::shortest;
use uavmp_paths::geom::Pose2;

const R: f64 = 1.0;

/// ẋ = cos θ, ẏ = sin θ (θ counter-clockwise from +x), θ̇ = ω, |ω| ≤ 1/R.
struct Car {
    from: [f64; 3],
    to: [f64; 3],
}

impl OcpProblem for Car {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        let (s, c) = x[2].sin_cos();
        dx[0] = c;
        dx[1] = s;
        dx[2] = u[0];
    }
    fn state_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE; 3]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        vec![Bound::new(-1.0 / R, 1.0 / R)]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 100.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        self.from.iter().map(|&v| Some(v)).collect()
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        self.to.iter().map(|&v| Some(v)).collect()
    }
}

#[test]
fn minimum_time_of_a_unit_speed_car_is_the_dubins_length() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let mut checked = 0;
    while checked < 6 {
        let a = Pose2::new(0.0, 0.0, rng.random_range(-PI..PI));
        let d = rng.random_range(3.0..7.0);
        let b_dir: f64 = rng.random_range(-PI..PI);
        let b = Pose2::new(d * b_dir.sin(), d * b_dir.cos(), rng.random_range(-PI..PI));
        let path = shortest(&a, &b, R);
        let len = path.length();
        // The guess: the Dubins path itself, θ = π/2 − ψ unwrapped, ω from its turns.
        let n = 60;
        let mut t = Vec::new();
        let mut x = Vec::new();
        let mut u = Vec::new();
        let mut theta_prev = FRAC_PI_2 - a.course;
        for k in 0..=n {
            let s = len * k as f64 / n as f64;
            let p = path.pose_at(s);
            let th = theta_prev + uavmp_paths::geom::wrap_pi((FRAC_PI_2 - p.course) - theta_prev);
            let omega = if k == 0 {
                0.0
            } else {
                (th - theta_prev) / (len / n as f64)
            };
            theta_prev = th;
            t.push(s);
            x.push(vec![p.x, p.y, th]);
            u.push(vec![omega.clamp(-1.0 / R, 1.0 / R)]);
        }
        let car = Car {
            from: [a.x, a.y, x[0][2]],
            to: [b.x, b.y, x[n][2]],
        };
        let sol = solve(
            &car,
            &Mesh::uniform(16, 8),
            &Guess { t, x, u: Some(u) },
            &SqpSettings::default(),
        );
        assert!(
            sol.status.is_converged(),
            "{:?} for {a:?} → {b:?}",
            sol.status
        );
        assert!(
            (sol.t_f - len).abs() <= 3e-3 * len,
            "{} word: GPM t_f {} vs Dubins length {len} ({a:?} → {b:?})",
            path.word.name(),
            sol.t_f
        );
        checked += 1;
    }
}
