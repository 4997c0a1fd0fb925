//! The GPM transcription on a multi-interval mesh (Benson et al. 2006; Garg et al. 2010 for
//! the multi-interval form): variables, defect and quadrature constraints, their exact
//! Jacobian (dual numbers) and the per-node Lagrangian Hessian blocks (the problem's closed
//! form of the dynamics' part where it has one, else hyper-dual numbers).
//! The mesh, the variables' layout and the points between the nodes are in `layout`; the
//! derivatives at the nodes in `derivatives`.

mod derivatives;
mod layout;

pub use layout::{BetweenPoint, Layout, Mesh, between_points};

use crate::problem::{Bound, OcpProblem};

/// Buffers for one node's states and controls live on the stack up to this size.
pub const MAX_DIM: usize = 32;
/// Path constraints per node on the stack; a problem keeps to the ones that matter to it
/// (the aircraft leg: the domes near its guess, `AircraftLeg::obstacles`).
pub const MAX_PATH: usize = 64;

/// States plus controls up to which `fs`/`gs` use a small stack buffer (the aircraft: 11).
const SMALL_DIM: usize = 16;
/// Points per gap between support points where the polynomials are bounded too.
pub const BETWEEN_PER_GAP: usize = 2;
/// Values of the constraints at one iterate.
pub struct Residuals {
    /// Defects then end-state rows (scaled).
    pub eq: Vec<f64>,
    /// Path constraints per node, node-major (g ≥ 0 wanted).
    pub path: Vec<f64>,
}

impl Residuals {
    /// ℓ1 norm of the violation, the filter's θ.
    pub fn theta_l1(&self) -> f64 {
        self.eq.iter().map(|v| v.abs()).sum::<f64>()
            + self.path.iter().map(|v| (-v).max(0.0)).sum::<f64>()
    }
    pub fn theta_inf(&self) -> f64 {
        let e = self.eq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.path.iter().fold(e, |a, v| a.max(-v))
    }
}

/// One node's linearisation: scaled f, its Jacobian over (x, u), path values and Jacobian.
pub struct NodeLin {
    pub f: Vec<f64>,
    /// Row-major n × (n+m).
    pub jf: Vec<f64>,
    pub g: Vec<f64>,
    /// Row-major n_path × (n+m).
    pub jg: Vec<f64>,
}

pub struct Transcription<'a, P: OcpProblem> {
    pub p: &'a P,
    pub lay: Layout,
    pub sx: Vec<f64>,
    pub su: Vec<f64>,
    pub ts: f64,
    pub n_path: usize,
    /// Scaled bounds of every NLP variable.
    pub bounds: Vec<Bound>,
    /// Constant objective gradient in scaled variables.
    pub obj: Vec<f64>,
    /// Diagonal quadratic objective terms Σ_v quad_obj[v]·z_v² (the control penalty of
    /// [`Transcription::set_control_penalty`]; zero by default).
    pub quad_obj: Vec<f64>,
    /// Columns of (x, u) on which f or g depend at all (others have zero Jacobian columns).
    pub jac_cols: Vec<usize>,
    /// Structural nonzeros of ∂f/∂(x,u) and ∂g/∂(x,u) as (row, col).
    pub jf_pat: Vec<(usize, usize)>,
    pub jg_pat: Vec<(usize, usize)>,
    /// Pairs (a ≤ b) of (x, u) with a nonzero second derivative of f or g.
    pub hess_pairs: Vec<(usize, usize)>,
    /// Per pair of `hess_pairs`: whether f, and whether g, has that second derivative (the
    /// other need not be evaluated for it).
    hess_parts: Vec<(bool, bool)>,
    /// Variables of the per-node Hessian block (in (x, u) numbering); t_f is appended.
    pub block_vars: Vec<usize>,
    /// Per interval, the points between and beyond its nodes where the state and control
    /// polynomials are held within their bounds too ([`Transcription::between_points`]).
    pub between: Vec<Vec<BetweenPoint>>,
    /// Which states, then controls, are bounded there (`OcpProblem::bounded_between_nodes`).
    pub between_vars: Vec<bool>,
    /// Entries and rows of the last `constraint_rows`, to reserve the next one's at once
    /// (a `Cell`: a transcription is not shared between threads).
    pub(crate) rows_size: std::cell::Cell<(usize, usize)>,
}

impl<'a, P: OcpProblem> Transcription<'a, P> {
    pub fn new(p: &'a P, mesh: &Mesh) -> Transcription<'a, P> {
        let n = p.n_states();
        let m = p.n_controls();
        let n_path = p.n_path();
        assert!(
            n <= MAX_DIM && m <= MAX_DIM && n_path <= MAX_PATH,
            "dimensions above {MAX_DIM} (path constraints above {MAX_PATH})"
        );
        let lay = Layout::new(n, m, mesh);
        let sx = p.state_scale();
        let su = p.control_scale();
        let ts = p.time_scale();
        let xb = p.state_bounds();
        let ub = p.control_bounds();
        let sc = |b: Bound, s: f64| Bound::new(b.lo / s, b.hi / s);
        let mut bounds = vec![Bound::FREE; lay.nvar];
        for (j, iv) in lay.ivs.iter().enumerate() {
            for k in 0..=iv.n {
                for i in 0..n {
                    bounds[lay.x(j, k) + i] = sc(xb[i], sx[i]);
                }
                if k > 0 {
                    for i in 0..m {
                        bounds[lay.u(j, k) + i] = sc(ub[i], su[i]);
                    }
                }
            }
        }
        for i in 0..n {
            bounds[lay.xf + i] = sc(xb[i], sx[i]);
        }
        for (i, v) in p.initial_state().iter().enumerate() {
            if let Some(v) = v {
                bounds[lay.x(0, 0) + i] = Bound::fixed(v / sx[i]);
            }
        }
        for (i, v) in p.final_state().iter().enumerate() {
            if let Some(v) = v {
                bounds[lay.xf + i] = Bound::fixed(v / sx[i]);
            }
        }
        bounds[lay.t] = sc(p.tf_bound(), ts);
        let mut obj = vec![0.0; lay.nvar];
        obj[lay.t] = p.objective_tf_weight() * ts;
        for (i, w) in p.objective_state_weights().iter().enumerate() {
            obj[lay.xf + i] = w * sx[i];
        }
        let mut tr = Transcription {
            p,
            lay,
            sx,
            su,
            ts,
            n_path,
            bounds,
            quad_obj: vec![0.0; obj.len()],
            obj,
            jac_cols: Vec::new(),
            jf_pat: Vec::new(),
            jg_pat: Vec::new(),
            hess_pairs: Vec::new(),
            hess_parts: Vec::new(),
            block_vars: Vec::new(),
            between: Vec::new(),
            between_vars: p.bounded_between_nodes(),
            rows_size: Default::default(),
        };
        tr.set_between_points(BETWEEN_PER_GAP);
        tr.probe_structure();
        tr
    }

    /// The (x, u) values of collocation node `node` from the NLP vector.
    #[inline]
    pub fn node_z<'b>(&self, z: &'b [f64], node: usize) -> &'b [f64] {
        let (j, k) = self.lay.nodes[node];
        let i = self.lay.x(j, k);
        &z[i..i + self.lay.n + self.lay.m]
    }

    /// Constraint values only (for the line search): the defects at the LG nodes, then per
    /// interval the end-state rows X_end − Σ_l L_l(1)·X_l (see [`LgInterval::end`]: with the
    /// defects satisfied this is exactly the Gauss-quadrature end state of the interval).
    pub fn residuals(&self, z: &[f64]) -> Residuals {
        let (n, np) = (self.lay.n, self.n_path);
        let lay = &self.lay;
        let t = z[lay.t];
        let mut eq = vec![0.0; lay.n_defect_rows() + lay.n_quad_rows()];
        let mut path = vec![0.0; lay.nodes.len() * np];
        let mut f = [0.0; MAX_DIM];
        for (node, &(j, k)) in lay.nodes.iter().enumerate() {
            let iv = &lay.ivs[j];
            let zk = self.node_z(z, node);
            self.fs(zk, &mut f);
            self.gs(zk, &mut path[node * np..(node + 1) * np]);
            let half = 0.5 * lay.frac[j] * t;
            for i in 0..n {
                let mut dx = 0.0;
                for l in 0..=iv.n {
                    dx += iv.d(k, l) * z[lay.x(j, l) + i];
                }
                eq[node * n + i] = dx - half * f[i];
            }
        }
        let q0 = lay.n_defect_rows();
        for (j, iv) in lay.ivs.iter().enumerate() {
            for i in 0..n {
                let mut xe = 0.0;
                for l in 0..=iv.n {
                    xe += iv.end[l] * z[lay.x(j, l) + i];
                }
                eq[q0 + j * n + i] = z[lay.x_end(j) + i] - xe;
            }
        }
        Residuals { eq, path }
    }

    pub fn objective(&self, z: &[f64]) -> f64 {
        self.obj
            .iter()
            .zip(&self.quad_obj)
            .zip(z)
            .map(|((a, q), b)| a * b + q * b * b)
            .sum()
    }

    /// Gradient of [`Transcription::objective`].
    pub fn objective_gradient(&self, z: &[f64]) -> Vec<f64> {
        self.obj
            .iter()
            .zip(&self.quad_obj)
            .zip(z)
            .map(|((a, q), b)| a + 2.0 * q * b)
            .collect()
    }

    /// Adds ε_i·∫ (u_i/scale_i)² dτ over normalised time τ = t/t_f ∈ [0, 1] to the objective
    /// (Gauss quadrature at the nodes; `weights[i]` = ε_i, missing entries 0). For controls
    /// that enter the dynamics linearly this removes the flat directions of singular arcs.
    pub fn set_control_penalty(&mut self, weights: &[f64]) {
        self.quad_obj = vec![0.0; self.lay.nvar];
        for &(j, k) in &self.lay.nodes {
            let w = self.lay.ivs[j].weights[k - 1] * 0.5 * self.lay.frac[j];
            for (i, e) in weights.iter().enumerate().take(self.lay.m) {
                self.quad_obj[self.lay.u(j, k) + i] = e * w;
            }
        }
    }

    /// Points between the nodes at `per_gap` per gap (`between_points`).
    pub fn set_between_points(&mut self, per_gap: usize) {
        self.between = self
            .lay
            .ivs
            .iter()
            .map(|iv| between_points(iv, per_gap))
            .collect();
    }
}
