//! Whether a leg's trajectory can be flown (docs/method.md "The flown trajectory"): its
//! control history integrated from the start state by the model crate's own dynamics,
//! against the target, the bounds at every instant, the domes of the whole mission and an
//! RK4 re-integration of every sample interval. Used on what the solver returns and, by the
//! coordinator, on what a worker returns.

use crate::aircraft_leg::{ALPHA, AircraftLeg, H, PSI, V, X, Y, state_vector, unwrap_course_near};
use crate::flown::{ControlHistory, fly};
use crate::problem::{Bound, OcpProblem};
use crate::solution::{GpmSolution, Trajectory};
use crate::verify::IntegrationSettings;
use uavmp_model::Obstacle;

/// What a leg must meet to be `converged` (docs/method.md "The flown trajectory").
pub mod flyable {
    /// Open-loop end error of the flown trajectory.
    pub const END_POSITION_M: f64 = 12.0;
    pub const END_SPEED_MPS: f64 = 0.5;
    pub const END_COURSE_DEG: f64 = 0.5;
    /// Each 1-s sample interval, integrated from its sample, reaches the next sample within.
    pub const SAMPLE_POSITION_M: f64 = 1.0;
    pub const SAMPLE_SPEED_MPS: f64 = 0.05;
    /// States and controls within their bounds up to this share of each bound's range.
    pub const BOUND_SHARE: f64 = 0.005;
    /// Spacing of the grid the flown trajectory is checked on, and of the samples.
    pub const GRID_S: f64 = 0.1;
    pub const SAMPLE_S: f64 = 1.0;
    /// Longest piece of the control history.
    pub const HOLD_S: f64 = 0.1;
}

/// The worst excursion of one state or control beyond its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundExcess {
    /// The state or control (uavmp_model::STATE_NAMES / CONTROL_NAMES), "none" inside.
    pub name: &'static str,
    /// Beyond the bound, in the variable's unit (m, m/s, rad, rad/s, 1).
    pub amount: f64,
    /// `amount` as a share of the bound's range.
    pub share: f64,
    pub t_s: f64,
}

/// What the independent integration of the flown trajectory shows.
#[derive(Debug, Clone)]
pub struct LegVerification {
    /// ‖(x, y, h)(t_f) − target‖ after integrating the control history from the start.
    pub end_position_error_m: f64,
    pub end_speed_error_mps: f64,
    /// |course error| modulo 360°.
    pub end_course_error_rad: f64,
    /// Worst error of a sample interval integrated from its sample by classic RK4 (an
    /// integrator other than the one that made the samples).
    pub max_sample_position_error_m: f64,
    pub max_sample_speed_error_mps: f64,
    /// Worst excursion of h, V, γ, α, μ and of the controls on the 0.1-s grid.
    pub worst_bound: BoundExcess,
    /// Smallest ‖P − P_o‖ − R_o over the grid and every dome of the leg's mission (true
    /// radii); +∞ without domes.
    pub min_obstacle_clearance_m: f64,
    /// What is flown: the control history and the states it gives on the 0.1-s grid and
    /// at the ≤ 1-s samples.
    pub history: ControlHistory,
    pub dense: Trajectory,
    pub samples: Trajectory,
    /// The checks of [`flyable`] that failed, each with its numbers; empty when flyable.
    pub failures: Vec<String>,
}

impl LegVerification {
    pub fn flyable(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Flies the solution's control history (the model crate's own f64 `state_derivative`,
/// independent of the generic dynamics the solver used) and checks it against [`flyable`].
/// `all_obstacles`: every dome of the mission, also those the solve left out.
pub fn verify_leg(
    leg: &AircraftLeg,
    sol: &GpmSolution,
    all_obstacles: &[Obstacle],
    s: &IntegrationSettings,
) -> LegVerification {
    let history = ControlHistory::of_solution(sol, &leg.control_bounds(), flyable::HOLD_S);
    // The start state is fixed but for α, which the solution chose.
    let mut x0 = state_vector(&leg.start).to_vec();
    x0[ALPHA] = sol.intervals[0].x[0][ALPHA];
    verify_flight(leg, history, &x0, all_obstacles, s)
}

/// The grid a flight is checked on: samples ≤ [`flyable::SAMPLE_S`] apart, each split into
/// pieces ≤ [`flyable::GRID_S`], so that samples lie on the grid; and the grid points per sample.
pub fn check_grid(t_f: f64) -> (Vec<f64>, usize) {
    let per = (flyable::SAMPLE_S / flyable::GRID_S).round() as usize;
    let k = (t_f / flyable::SAMPLE_S).ceil().max(1.0) as usize;
    (
        crate::flown::uniform_grid(t_f, t_f / (k * per) as f64 * (1.0 + 1e-12)),
        per,
    )
}

/// Flies `history` from `x0` (the model crate's f64 dynamics) and checks the flight against
/// [`flyable`]: the leg's target, its bounds, every dome of `all_obstacles`.
pub fn verify_flight(
    leg: &AircraftLeg,
    history: ControlHistory,
    x0: &[f64],
    all_obstacles: &[Obstacle],
    s: &IntegrationSettings,
) -> LegVerification {
    let ac = &leg.aircraft;
    let ub = leg.control_bounds();
    let xb = leg.state_bounds();
    let rhs = |x: &[f64], u: &[f64], dx: &mut [f64]| {
        let xa: [f64; 8] = x.try_into().expect("8 states");
        dx.copy_from_slice(&ac.state_derivative(&xa, &[u[0], u[1], u[2]]));
    };
    let (grid, per) = check_grid(history.duration_s());
    let dense = fly(rhs, &history, x0, &grid, s);
    let samples = Trajectory {
        t: dense.t.iter().step_by(per).cloned().collect(),
        x: dense.x.iter().step_by(per).cloned().collect(),
        u: dense.u.iter().step_by(per).cloned().collect(),
    };
    let mut worst = BoundExcess {
        name: "none",
        amount: 0.0,
        share: 0.0,
        t_s: 0.0,
    };
    let mut consider = |name: &'static str, b: &Bound, v: f64, t: f64| {
        let amount = b.violation(v);
        let share = amount / (b.hi - b.lo);
        if amount > 0.0 && share > worst.share {
            worst = BoundExcess {
                name,
                amount,
                share,
                t_s: t,
            };
        }
    };
    let mut clearance = f64::INFINITY;
    for (i, xs) in dense.x.iter().enumerate() {
        for (k, b) in xb.iter().enumerate() {
            if b.lo.is_finite() && b.hi.is_finite() {
                consider(uavmp_model::STATE_NAMES[k], b, xs[k], dense.t[i]);
            }
        }
        for o in all_obstacles {
            clearance = clearance.min(o.clearance([xs[X], xs[Y], xs[H]]));
        }
    }
    // The history is constant on each piece: its breakpoint values are all it takes.
    for (i, u) in history.u.iter().enumerate() {
        for (k, b) in ub.iter().enumerate() {
            consider(uavmp_model::CONTROL_NAMES[k], b, u[k], history.t_s[i]);
        }
    }
    let (mut sp, mut sv) = (0.0f64, 0.0f64);
    for i in 0..samples.t.len().saturating_sub(1) {
        let x = rk4_over(
            &rhs,
            &history,
            &samples.x[i],
            samples.t[i],
            samples.t[i + 1],
        );
        let n = &samples.x[i + 1];
        sp = sp.max(((x[X] - n[X]).powi(2) + (x[Y] - n[Y]).powi(2) + (x[H] - n[H]).powi(2)).sqrt());
        sv = sv.max((x[V] - n[V]).abs());
    }
    let e = dense.x.last().expect("at least the start").clone();
    let tgt = &leg.end;
    let dc = unwrap_course_near(e[PSI] - tgt.course, 0.0).abs();
    let end_p = ((e[X] - tgt.x).powi(2) + (e[Y] - tgt.y).powi(2) + (e[H] - tgt.h).powi(2)).sqrt();
    let end_v = (e[V] - tgt.v).abs();
    use flyable::*;
    let mut failures = Vec::new();
    if !(end_p <= END_POSITION_M && end_v <= END_SPEED_MPS && dc.to_degrees() <= END_COURSE_DEG) {
        failures.push(format!(
            "the flown end misses the target by {end_p:.2} m, {end_v:.3} m/s, {:.3}° (limits {END_POSITION_M} m, {END_SPEED_MPS} m/s, {END_COURSE_DEG}°)",
            dc.to_degrees()
        ));
    }
    if !(sp <= SAMPLE_POSITION_M && sv <= SAMPLE_SPEED_MPS) {
        failures.push(format!(
            "a 1-s sample interval integrated from its sample misses the next sample by {sp:.3} m, {sv:.4} m/s (limits {SAMPLE_POSITION_M} m, {SAMPLE_SPEED_MPS} m/s)"
        ));
    }
    if worst.share > BOUND_SHARE {
        failures.push(format!(
            "{} leaves its bounds by {:.4} ({:.2} % of its range, limit {:.1} %) at t = {:.1} s",
            worst.name,
            worst.amount,
            100.0 * worst.share,
            100.0 * BOUND_SHARE,
            worst.t_s
        ));
    }
    if clearance < 0.0 {
        failures.push(format!(
            "the flown trajectory enters a no-fly dome by {:.1} m",
            -clearance
        ));
    }
    LegVerification {
        end_position_error_m: end_p,
        end_speed_error_mps: end_v,
        end_course_error_rad: dc,
        max_sample_position_error_m: sp,
        max_sample_speed_error_mps: sv,
        worst_bound: worst,
        min_obstacle_clearance_m: clearance,
        history,
        dense,
        samples,
        failures,
    }
}

/// Classic fourth-order Runge–Kutta from (t0, x0) to t1 over the history, steps ≤ 0.01 s
/// that end on the history's breakpoints (the controls are constant within each step).
fn rk4_over<F: Fn(&[f64], &[f64], &mut [f64])>(
    rhs: &F,
    h: &ControlHistory,
    x0: &[f64],
    t0: f64,
    t1: f64,
) -> Vec<f64> {
    // The breakpoints inside (t0, t1), then t1.
    let first = h.t_s.partition_point(|t| *t <= t0);
    let inside = h.t_s[first..].iter().take_while(|t| **t < t1);
    let stops = inside.cloned().chain(std::iter::once(t1));
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut xs = vec![0.0; n];
    let along = |xs: &mut [f64], x: &[f64], k: &[f64], c: f64| {
        for ((s, a), b) in xs.iter_mut().zip(x).zip(k) {
            *s = a + c * b;
        }
    };
    let mut t = t0;
    for stop in stops {
        let steps = ((stop - t) / 0.01).ceil().max(1.0) as usize;
        let dt = (stop - t) / steps as f64;
        let u = h.at(0.5 * (t + stop));
        for _ in 0..steps {
            rhs(&x, u, &mut k1);
            along(&mut xs, &x, &k1, 0.5 * dt);
            rhs(&xs, u, &mut k2);
            along(&mut xs, &x, &k2, 0.5 * dt);
            rhs(&xs, u, &mut k3);
            along(&mut xs, &x, &k3, dt);
            rhs(&xs, u, &mut k4);
            for i in 0..n {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        t = stop;
    }
    x
}
