//! The optimal-control problem a GPM solve takes: dimensions, dynamics and path constraints
//! written once over a generic scalar (so f64, dual and hyper-dual numbers all run the same
//! code and derivatives are exact), bounds, fixed boundary values and a Mayer objective.

use num_dual::DualNum;

/// Scalars the dynamics are written over: f64 for evaluation, `DualSVec64<12>` for a
/// node's Jacobian (`Dual64` per column beyond 12 columns), `HyperDual64` for the
/// Lagrangian Hessian.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// A closed interval; infinite ends mean "unbounded".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    pub lo: f64,
    pub hi: f64,
}

impl Bound {
    pub const FREE: Bound = Bound {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    pub fn new(lo: f64, hi: f64) -> Bound {
        Bound { lo, hi }
    }
    pub fn fixed(v: f64) -> Bound {
        Bound { lo: v, hi: v }
    }
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.lo).min(self.hi)
    }
    /// How far `v` lies outside the interval (0 inside).
    pub fn violation(&self, v: f64) -> f64 {
        (self.lo - v).max(v - self.hi).max(0.0)
    }
}

/// An autonomous optimal control problem on t ∈ [0, t_f] with free or fixed t_f:
/// minimise `objective_tf_weight()·t_f + Σ objective_state_weights()[i]·x_i(t_f)`
/// subject to ẋ = f(x, u), path constraints g(x, u) ≥ 0 and bounds.
/// A Lagrange cost ∫ L dt becomes a Mayer cost through an added quadrature state
/// (ẋ_q = L, x_q(0) = 0, weight 1 on x_q(t_f)); a time-dependent f gets a clock state.
pub trait OcpProblem: Sync {
    fn n_states(&self) -> usize;
    fn n_controls(&self) -> usize;
    /// Number of path constraints g(x, u) ≥ 0 per node.
    fn n_path(&self) -> usize {
        0
    }
    /// ẋ = f(x, u), written into `dx` (every entry: the output buffers are reused).
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]);
    /// Σᵢ wᵢ ∇²fᵢ(x, u) over (x, u) in physical units, row-major (n + m)² into `out`; false
    /// (the default) when the problem has no closed form: the transcription then takes the
    /// second derivatives from hyper-dual evaluations of `dynamics`.
    fn dynamics_hessian(&self, _x: &[f64], _u: &[f64], _w: &[f64], _out: &mut [f64]) -> bool {
        false
    }
    /// g(x, u) ≥ 0 at every collocation node, written into `g` (every entry, as for
    /// `dynamics`; the default with `n_path` = 0 writes none). Keep it O(1) near the boundary.
    fn path<S: Scalar>(&self, _x: &[S], _u: &[S], _g: &mut [S]) {}
    /// Whether path constraint `i` needs a QP row at a node with state `x`; a row left out
    /// of the QP is still counted in the line search's violation. Lets far obstacles drop out.
    fn path_relevant(&self, _i: usize, _x: &[f64]) -> bool {
        true
    }
    /// Which states, then controls, have their polynomials bounded between the nodes too
    /// (`SqpSettings::between_margin`); all by default.
    fn bounded_between_nodes(&self) -> Vec<bool> {
        vec![true; self.n_states() + self.n_controls()]
    }
    fn state_bounds(&self) -> Vec<Bound>;
    fn control_bounds(&self) -> Vec<Bound>;
    fn tf_bound(&self) -> Bound;
    /// Fixed state components at t = 0 (None = free).
    fn initial_state(&self) -> Vec<Option<f64>>;
    /// Fixed state components at t = t_f (None = free).
    fn final_state(&self) -> Vec<Option<f64>>;
    fn objective_tf_weight(&self) -> f64 {
        1.0
    }
    fn objective_state_weights(&self) -> Vec<f64> {
        vec![0.0; self.n_states()]
    }
    /// Typical magnitudes: the solver works in x / scale, u / scale, t / time_scale.
    fn state_scale(&self) -> Vec<f64> {
        vec![1.0; self.n_states()]
    }
    fn control_scale(&self) -> Vec<f64> {
        vec![1.0; self.n_controls()]
    }
    fn time_scale(&self) -> f64 {
        1.0
    }
}

/// `P` with its final time fixed at `t_f` (s): the same dynamics, bounds and boundary values,
/// so a solve of it looks for a feasible trajectory of that duration (the objective's other
/// terms, such as a control penalty, still apply). A start for the free-time problem where
/// a free t_f collapses before the trajectory is feasible.
pub struct FixedDuration<'a, P: OcpProblem> {
    pub problem: &'a P,
    pub t_f: f64,
}

impl<P: OcpProblem> OcpProblem for FixedDuration<'_, P> {
    fn n_states(&self) -> usize {
        self.problem.n_states()
    }
    fn n_controls(&self) -> usize {
        self.problem.n_controls()
    }
    fn n_path(&self) -> usize {
        self.problem.n_path()
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        self.problem.dynamics(x, u, dx)
    }
    fn dynamics_hessian(&self, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) -> bool {
        self.problem.dynamics_hessian(x, u, w, out)
    }
    fn path<S: Scalar>(&self, x: &[S], u: &[S], g: &mut [S]) {
        self.problem.path(x, u, g)
    }
    fn path_relevant(&self, i: usize, x: &[f64]) -> bool {
        self.problem.path_relevant(i, x)
    }
    fn bounded_between_nodes(&self) -> Vec<bool> {
        self.problem.bounded_between_nodes()
    }
    fn state_bounds(&self) -> Vec<Bound> {
        self.problem.state_bounds()
    }
    fn control_bounds(&self) -> Vec<Bound> {
        self.problem.control_bounds()
    }
    fn tf_bound(&self) -> Bound {
        Bound::fixed(self.problem.tf_bound().clamp(self.t_f))
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        self.problem.initial_state()
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        self.problem.final_state()
    }
    fn objective_tf_weight(&self) -> f64 {
        self.problem.objective_tf_weight()
    }
    fn objective_state_weights(&self) -> Vec<f64> {
        self.problem.objective_state_weights()
    }
    fn state_scale(&self) -> Vec<f64> {
        self.problem.state_scale()
    }
    fn control_scale(&self) -> Vec<f64> {
        self.problem.control_scale()
    }
    fn time_scale(&self) -> f64 {
        self.problem.time_scale()
    }
}
