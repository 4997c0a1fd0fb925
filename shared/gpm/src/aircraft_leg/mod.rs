//! The aircraft leg of docs/specification.md "Stage 3": minimum-time flight between two fully fixed
//! boundary states (α free) under the specification's point-mass model and bounds, clear of hemispherical
//! obstacles; initial guesses (the straight-line SI of docs/prototype-notes.md) and verification.
//!
//! Pieces: `guess` (the straight-line guess and course unwrapping), `solve` (meshing,
//! coarse start, both turn directions, refinement, the leg's solution), `specs` (the
//! article's legs); this file holds the model: dynamics, bounds and obstacles.

mod guess;
mod hessian;
mod solve;
mod specs;
mod steady;
mod summary;

pub use guess::{InitialGuess, end_course_candidates, straight_line_guess, unwrap_course_near};
pub use hessian::aircraft_dynamics_hessian;
pub use solve::*;
pub use specs::{LegSpec, article_legs, hand_made_hard_legs};
pub use steady::STEADY_SHARE;
pub use summary::LegSummary;

pub use crate::flight_check::{BoundExcess, LegVerification, flyable, verify_leg};
use crate::problem::{Bound, OcpProblem, Scalar};
use crate::solution::{GpmSolution, Trajectory};
use crate::sqp::{Guess, SolveStatus, SqpSettings, solve};
use crate::transcription::{MAX_PATH, Mesh};
use crate::verify::IntegrationSettings;
use std::f64::consts::TAU;
use uavmp_model::aircraft::RHO0_KGPM3;
use uavmp_model::{Aircraft, Obstacle, StateRad};

/// State indices (uavmp_model::STATE_NAMES order).
pub const X: usize = 0;
pub const Y: usize = 1;
pub const H: usize = 2;
pub const V: usize = 3;
pub const GAMMA: usize = 4;
pub const PSI: usize = 5;
pub const ALPHA: usize = 6;
pub const MU: usize = 7;

/// The specification's dynamics over any scalar; the same equations as `Aircraft::state_derivative`.
pub fn aircraft_dynamics<S: Scalar>(ac: &Aircraft, x: &[S], u: &[S], dx: &mut [S]) {
    let (h, v, gamma, psi, alpha, mu) = (x[H], x[V], x[GAMMA], x[PSI], x[ALPHA], x[MU]);
    let rho = (S::from(1.0) - h * (0.0065 / 288.15)).powf(4.2559) * RHO0_KGPM3;
    let q = rho * v * v * 0.5;
    let cl = alpha * ac.cl_alpha + ac.cl0;
    let cd = cl * cl * ac.k_induced + ac.cd0;
    let lift = q * cl * ac.wing_area_m2;
    let drag = q * cd * ac.wing_area_m2;
    let thrust = u[2] * rho * (ac.thrust_max_n / RHO0_KGPM3);
    let (m, g) = (ac.mass_kg, ac.gravity_mps2);
    let (sa, ca) = alpha.sin_cos();
    let (sg, cg) = gamma.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let (sm, cm) = mu.sin_cos();
    let normal = lift + thrust * sa;
    dx[X] = v * cg * sp;
    dx[Y] = v * cg * cp;
    dx[H] = v * sg;
    dx[V] = (thrust * ca - drag) / m - sg * g;
    dx[GAMMA] = (normal * cm - cg * (m * g)) / (v * m);
    dx[PSI] = normal * sm / (v * m * cg);
    dx[ALPHA] = u[0];
    dx[MU] = u[1];
}

pub fn state_vector(s: &StateRad) -> [f64; 8] {
    [s.x, s.y, s.h, s.v, s.pitch, s.course, 0.0, s.roll]
}

/// One leg as an optimal control problem.
#[derive(Debug, Clone)]
pub struct AircraftLeg {
    pub aircraft: Aircraft,
    pub start: StateRad,
    /// The end state with its course already unwrapped relative to the start.
    pub end: StateRad,
    pub obstacles: Vec<Obstacle>,
    /// Added to every obstacle radius at the nodes, for what happens between nodes.
    pub margin_m: f64,
}

impl AircraftLeg {
    fn radius(&self, o: &Obstacle) -> f64 {
        o.radius_m + self.margin_m
    }
}

impl OcpProblem for AircraftLeg {
    fn n_states(&self) -> usize {
        8
    }
    fn n_controls(&self) -> usize {
        3
    }
    fn n_path(&self) -> usize {
        self.obstacles.len()
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        aircraft_dynamics(&self.aircraft, x, u, dx)
    }
    fn dynamics_hessian(&self, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) -> bool {
        aircraft_dynamics_hessian(&self.aircraft, x, u, w, out);
        true
    }
    /// r²/R² − 1 ≥ 0: smooth everywhere (unlike r − R at the centre) and O(1) near the dome.
    fn path<S: Scalar>(&self, x: &[S], _u: &[S], g: &mut [S]) {
        for (gi, o) in g.iter_mut().zip(&self.obstacles) {
            let r = self.radius(o);
            let dx = (x[X] - o.x_m) / r;
            let dy = (x[Y] - o.y_m) / r;
            let dz = (x[H] - o.z_m) / r;
            *gi = dx * dx + dy * dy + dz * dz - 1.0;
        }
    }
    /// Nodes farther than 2R horizontally from an obstacle get no QP row for it (−35 % QP
    /// time in docs/prototype-notes.md); the line search still sees the constraint.
    fn path_relevant(&self, i: usize, x: &[f64]) -> bool {
        let o = &self.obstacles[i];
        let r = self.radius(o);
        (x[X] - o.x_m).hypot(x[Y] - o.y_m) <= 2.0 * r
    }
    /// α, μ and the controls: their polynomials overshot between the nodes (bang–bang rate
    /// arcs, a chattering throttle). h, V and γ are smooth; rows for them doubled the
    /// median solve time (the V_max arc makes them degenerate) while V, the worst, stayed
    /// within 0.48 % of its range without them (decision 0019).
    fn bounded_between_nodes(&self) -> Vec<bool> {
        let mut b = vec![false; 8 + 3];
        for i in [ALPHA, MU, 8, 9, 10] {
            b[i] = true;
        }
        b
    }
    fn state_bounds(&self) -> Vec<Bound> {
        let a = &self.aircraft;
        vec![
            Bound::FREE,
            Bound::FREE,
            Bound::new(a.h_min_m, a.h_max_m),
            Bound::new(a.speed_min_mps, a.speed_max_mps),
            Bound::new(-a.pitch_max_rad, a.pitch_max_rad),
            Bound::FREE,
            Bound::new(a.alpha_min_rad, a.alpha_max_rad),
            Bound::new(-a.roll_max_rad, a.roll_max_rad),
        ]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        let a = &self.aircraft;
        vec![
            Bound::new(-a.alpha_rate_max_rps, a.alpha_rate_max_rps),
            Bound::new(-a.roll_rate_max_rps, a.roll_rate_max_rps),
            Bound::new(a.throttle_min, a.throttle_max),
        ]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(1.0, 1e5)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        boundary(&self.start)
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        boundary(&self.end)
    }
    /// docs/prototype-notes.md: positions by 10 km, speed by 100 m/s, time by 100 s, angles in rad;
    /// the angle rates by their ~0.1 rad/s bounds.
    fn state_scale(&self) -> Vec<f64> {
        vec![1e4, 1e4, 1e4, 100.0, 1.0, 1.0, 1.0, 1.0]
    }
    fn control_scale(&self) -> Vec<f64> {
        vec![0.1, 0.1, 1.0]
    }
    fn time_scale(&self) -> f64 {
        100.0
    }
}

/// The seven fixed boundary values of docs/specification.md (x, y, h, V, γ, ψ, μ); α is free.
fn boundary(s: &StateRad) -> Vec<Option<f64>> {
    let mut v: Vec<Option<f64>> = state_vector(s).into_iter().map(Some).collect();
    v[ALPHA] = None;
    v
}
