//! Known-answer problems through both generic GPM solvers, the SQP and the interior-point
//! method: brachistochrone, Zermelo with a constant current, Bryson–Denham (Lagrange cost
//! via a quadrature state) and a unit-speed vehicle's minimum-time turn
//! (bang–singular–bang control).

use std::f64::consts::PI;
use uavmp_gpm::ipm::{IpmSettings, solve_ipm};
use uavmp_gpm::{
    Bound, GpmSolution, Guess, Mesh, OcpProblem, Scalar, SqpSettings, integrate, solve,
};

/// The problem solved by each method: ("sqp" | "ipm", solution).
fn both<P: OcpProblem>(
    p: &P,
    mesh: &Mesh,
    g: &Guess,
    s: &SqpSettings,
) -> [(&'static str, GpmSolution); 2] {
    [
        ("sqp", solve(p, mesh, g, s)),
        ("ipm", solve_ipm(p, mesh, g, s, &IpmSettings::default())),
    ]
}

const G: f64 = 9.80665;

struct Brachistochrone;
impl OcpProblem for Brachistochrone {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        let (s, c) = u[0].sin_cos();
        dx[0] = x[2] * s;
        dx[1] = -(x[2] * c);
        dx[2] = c * G;
    }
    /// v ≥ 0 removes the mirror (v, θ) ≡ (−v, θ + π) that gives the NLP spurious minima.
    fn state_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE, Bound::FREE, Bound::new(0.0, f64::INFINITY)]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        vec![Bound::new(-PI, PI)]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 10.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), Some(10.0), Some(0.0)]
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        vec![Some(10.0), Some(5.0), None]
    }
}

struct Zermelo;
impl OcpProblem for Zermelo {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, _x: &[S], u: &[S], dx: &mut [S]) {
        let (s, c) = u[0].sin_cos();
        dx[0] = c + 0.5;
        dx[1] = s - 0.3;
    }
    fn state_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE; 2]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        vec![Bound::new(-PI, PI)]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 20.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), Some(0.0)]
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        vec![Some(3.0), Some(2.0)]
    }
}

/// Bryson–Denham with ℓ = 1/9: min ½∫u² on [0, 1], x ≤ ℓ; the cost is the third state.
struct BrysonDenham;
impl OcpProblem for BrysonDenham {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        dx[0] = x[1];
        dx[1] = u[0];
        dx[2] = u[0] * u[0] * 0.5;
    }
    fn state_bounds(&self) -> Vec<Bound> {
        vec![
            Bound::new(f64::NEG_INFINITY, 1.0 / 9.0),
            Bound::FREE,
            Bound::FREE,
        ]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE]
    }
    fn tf_bound(&self) -> Bound {
        Bound::fixed(1.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), Some(1.0), Some(0.0)]
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), Some(-1.0), None]
    }
    fn objective_tf_weight(&self) -> f64 {
        0.0
    }
    fn objective_state_weights(&self) -> Vec<f64> {
        vec![0.0, 0.0, 1.0]
    }
}

/// ẋ = cosθ, ẏ = sinθ, θ̇ = ω, |ω| ≤ 1, from (0, 0, 0) to (4, 4, π/2) in minimum time.
struct UnitTurn;
impl OcpProblem for UnitTurn {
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
        vec![Bound::new(-1.0, 1.0)]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 50.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), Some(0.0), Some(0.0)]
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        vec![Some(4.0), Some(4.0), Some(PI / 2.0)]
    }
}

fn line_guess(x0: &[f64], x1: &[f64], u: &[f64], tf: f64) -> Guess {
    let k = 10;
    let t: Vec<f64> = (0..=k).map(|i| tf * i as f64 / k as f64).collect();
    Guess {
        x: (0..=k)
            .map(|i| {
                let s = i as f64 / k as f64;
                x0.iter().zip(x1).map(|(a, b)| a + s * (b - a)).collect()
            })
            .collect(),
        u: Some(vec![u.to_vec(); k + 1]),
        t,
    }
}

#[test]
fn brachistochrone_time() {
    // Control ramping up from 0: a start with θ ≈ π/2 at v = 0 sits near the spurious
    // stationary point where the bead waits at rest.
    let mut g = line_guess(&[0.0, 10.0, 0.0], &[10.0, 5.0, 9.9], &[1.0], 2.0);
    g.u = Some(
        (0..g.t.len())
            .map(|i| vec![1.7 * i as f64 / 10.0])
            .collect(),
    );
    for x in &mut g.x {
        // Speed from energy conservation along the line.
        x[2] = (2.0 * G * (10.0 - x[1])).sqrt();
    }
    for (method, sol) in both(
        &Brachistochrone,
        &Mesh::uniform(4, 10),
        &g,
        &SqpSettings {
            // Clipped curvature lets the QP swing θ across its whole range (|Δθ| ≈ 2π) and the
            // iterates drift away; mirrored curvature keeps those steps bounded.
            mirror_negative_curvature: true,
            ..Default::default()
        },
    ) {
        assert!(
            sol.status.is_converged(),
            "{method}: {:?} {:?}",
            sol.status,
            sol.stats
        );
        assert!(
            (sol.t_f - 1.801_603_122_5).abs() < 1e-8,
            "{method}: t_f {}",
            sol.t_f
        );
        // The solution's own controls fly it to the end point.
        let tr = integrate(&Brachistochrone, &sol, &Default::default());
        let end = tr.x.last().unwrap();
        assert!(
            (end[0] - 10.0).abs() < 1e-6 && (end[1] - 5.0).abs() < 1e-6,
            "{method}: {end:?}"
        );
    }
}

#[test]
fn zermelo_constant_current() {
    let g = line_guess(&[0.0, 0.0], &[3.0, 2.0], &[0.5], 3.0);
    for (method, sol) in both(&Zermelo, &Mesh::uniform(2, 6), &g, &SqpSettings::default()) {
        assert!(sol.status.is_converged(), "{method}: {:?}", sol.status);
        assert!(
            (sol.t_f - 3.279_258_620_014).abs() < 1e-8,
            "{method}: t_f {}",
            sol.t_f
        );
    }
}

#[test]
fn bryson_denham_cost() {
    let g = line_guess(&[0.0, 1.0, 0.0], &[0.0, -1.0, 4.0], &[-2.0], 1.0);
    for (method, sol) in both(
        &BrysonDenham,
        &Mesh::uniform(6, 8),
        &g,
        &SqpSettings::default(),
    ) {
        assert!(sol.status.is_converged(), "{method}: {:?}", sol.status);
        let j = sol.x_final[2];
        // Node-only path constraints may undercut the continuous optimum slightly; the
        // interior point also bounds x between the nodes, so it may not.
        assert!(j < 4.0 + 1e-4 && j > 4.0 - 2e-3, "{method}: J {j}");
    }
}

#[test]
fn unit_speed_min_time_turn() {
    let g = line_guess(&[0.0, 0.0, 0.0], &[4.0, 4.0, PI / 2.0], &[0.27], 5.66);
    let exact = 5.813_437_013_914_182;
    for (method, sol) in both(
        &UnitTurn,
        &Mesh::uniform(12, 8),
        &g,
        &SqpSettings::default(),
    ) {
        assert!(
            sol.status.is_converged(),
            "{method}: {:?} {:?}",
            sol.status,
            sol.stats
        );
        assert!(
            (sol.t_f - exact).abs() < 2e-3,
            "{method}: t_f {} vs {exact}",
            sol.t_f
        );
    }
}

/// The brachistochrone given at most 1 s, where the fastest descent takes 1.80 s: no
/// trajectory exists, and the SQP gives up well before its iteration limit instead of
/// spending every iteration on it.
struct HurriedBrachistochrone;
impl OcpProblem for HurriedBrachistochrone {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        Brachistochrone.dynamics(x, u, dx)
    }
    fn state_bounds(&self) -> Vec<Bound> {
        Brachistochrone.state_bounds()
    }
    fn control_bounds(&self) -> Vec<Bound> {
        Brachistochrone.control_bounds()
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 1.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        Brachistochrone.initial_state()
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        Brachistochrone.final_state()
    }
}

#[test]
fn sqp_gives_up_on_an_infeasible_problem_before_its_iteration_limit() {
    let g = line_guess(&[0.0, 10.0, 0.0], &[10.0, 5.0, 9.9], &[1.0], 1.0);
    let s = SqpSettings {
        mirror_negative_curvature: true,
        ..Default::default()
    };
    let sol = solve(&HurriedBrachistochrone, &Mesh::uniform(4, 10), &g, &s);
    eprintln!(
        "{:?} after {} QPs (limit {})",
        sol.status, sol.stats.qps, s.max_qps
    );
    // Given up by the stall rule, not by a failed QP (also `SolverFailed`).
    assert!(
        matches!(&sol.status, uavmp_gpm::SolveStatus::SolverFailed { reason } if reason.contains("gave up")),
        "{:?}",
        sol.status
    );
    assert!(sol.stats.qps < s.max_qps, "{} QPs", sol.stats.qps);
}
