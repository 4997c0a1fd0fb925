//! The GPM transcription on a multi-interval mesh (Benson et al. 2006; Garg et al. 2010 for
//! the multi-interval form): variables, defect and quadrature constraints, their exact
//! Jacobian (dual numbers) and the per-node Lagrangian Hessian blocks (hyper-dual numbers).
//! The mesh, the variables' layout and the points between the nodes are in `layout`.

mod layout;

pub use layout::{BetweenPoint, Layout, Mesh, between_points};

use crate::problem::{Bound, OcpProblem, Scalar};
use num_dual::{Dual64, HyperDual64};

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
        };
        tr.set_between_points(BETWEEN_PER_GAP);
        tr.probe_structure();
        tr
    }

    /// Finds the structural zeros of the Jacobian and Hessian by evaluating them at a few
    /// pseudo-random points inside the bounds: a derivative that vanishes at all of them is
    /// (almost surely) identically zero, and leaving it out keeps the QP sparse.
    fn probe_structure(&mut self) {
        let (n, m, np) = (self.lay.n, self.lay.m, self.n_path);
        let nz = n + m;
        let xb = self.p.state_bounds();
        let ub = self.p.control_bounds();
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pick = |b: Bound, s: f64| -> f64 {
            let r = rnd();
            // Sample within the scaled bounds when they are finite, else a unit-sized box.
            let (lo, hi) = (
                if b.lo.is_finite() { b.lo / s } else { -1.0 },
                if b.hi.is_finite() { b.hi / s } else { 1.0 },
            );
            let (lo, hi) = if hi > lo {
                (lo, hi)
            } else {
                (lo - 1.0, lo + 1.0)
            };
            lo + (0.1 + 0.8 * r) * (hi - lo)
        };
        let mut jf_nz = vec![false; n * nz];
        let mut jg_nz = vec![false; np * nz];
        let mut hf_nz = vec![false; nz * nz];
        let mut hg_nz = vec![false; nz * nz];
        for _ in 0..3 {
            let mut z: Vec<f64> = Vec::with_capacity(nz);
            for i in 0..n {
                z.push(pick(xb[i], self.sx[i]));
            }
            for i in 0..m {
                z.push(pick(ub[i], self.su[i]));
            }
            let all: Vec<usize> = (0..nz).collect();
            let lin = self.node_lin_cols(&z, &all);
            for (a, v) in jf_nz.iter_mut().zip(&lin.jf) {
                *a |= *v != 0.0 || !v.is_finite();
            }
            for (a, v) in jg_nz.iter_mut().zip(&lin.jg) {
                *a |= *v != 0.0 || !v.is_finite();
            }
            for a in 0..nz {
                for b in a..nz {
                    let (hf, hg) = self.second_derivative(&z, a, b);
                    let nonzero = |v: &f64| *v != 0.0 || !v.is_finite();
                    hf_nz[a * nz + b] |= hf.iter().any(nonzero);
                    hg_nz[a * nz + b] |= hg.iter().any(nonzero);
                }
            }
        }
        self.jac_cols = (0..nz)
            .filter(|&c| (0..n).any(|r| jf_nz[r * nz + c]) || (0..np).any(|r| jg_nz[r * nz + c]))
            .collect();
        self.jf_pat = (0..n)
            .flat_map(|r| (0..nz).map(move |c| (r, c)))
            .filter(|&(r, c)| jf_nz[r * nz + c])
            .collect();
        self.jg_pat = (0..np)
            .flat_map(|r| (0..nz).map(move |c| (r, c)))
            .filter(|&(r, c)| jg_nz[r * nz + c])
            .collect();
        self.hess_pairs = (0..nz)
            .flat_map(|a| (a..nz).map(move |b| (a, b)))
            .filter(|&(a, b)| hf_nz[a * nz + b] || hg_nz[a * nz + b])
            .collect();
        self.hess_parts = self
            .hess_pairs
            .iter()
            .map(|&(a, b)| (hf_nz[a * nz + b], hg_nz[a * nz + b]))
            .collect();
        // t_f multiplies f, so the block couples t_f with every column f depends on.
        let mut bv: Vec<usize> = self
            .jac_cols
            .iter()
            .cloned()
            .filter(|&c| (0..n).any(|r| jf_nz[r * nz + c]))
            .collect();
        for &(a, b) in &self.hess_pairs {
            bv.push(a);
            bv.push(b);
        }
        bv.sort_unstable();
        bv.dedup();
        self.block_vars = bv;
    }

    /// Scaled dynamics: d(x/sx)/d(t/ts) = f(x, u)·ts/sx.
    #[inline]
    pub fn fs<S: Scalar>(&self, z: &[S], out: &mut [S]) {
        // A buffer just large enough: these run once per node and per derivative pair, and
        // zeroing 2 × MAX_DIM hyper-duals each time was 5 % of a leg's time.
        if self.lay.n + self.lay.m <= SMALL_DIM {
            self.fs_in::<S, SMALL_DIM>(z, out)
        } else {
            self.fs_in::<S, { 2 * MAX_DIM }>(z, out)
        }
    }

    #[inline]
    fn fs_in<S: Scalar, const K: usize>(&self, z: &[S], out: &mut [S]) {
        let (n, m) = (self.lay.n, self.lay.m);
        let xu = self.unscaled::<S, K>(z);
        self.p.dynamics(&xu[..n], &xu[n..n + m], &mut out[..n]);
        for i in 0..n {
            out[i] *= self.ts / self.sx[i];
        }
    }

    /// (x, u) in physical units from the scaled node values, in one buffer.
    #[inline]
    fn unscaled<S: Scalar, const K: usize>(&self, z: &[S]) -> [S; K] {
        let (n, m) = (self.lay.n, self.lay.m);
        let mut xu = [S::from(0.0); K];
        for i in 0..n {
            xu[i] = z[i] * self.sx[i];
        }
        for i in 0..m {
            xu[n + i] = z[n + i] * self.su[i];
        }
        xu
    }

    #[inline]
    pub fn gs<S: Scalar>(&self, z: &[S], out: &mut [S]) {
        if self.n_path == 0 {
            return;
        }
        if self.lay.n + self.lay.m <= SMALL_DIM {
            self.gs_in::<S, SMALL_DIM>(z, out)
        } else {
            self.gs_in::<S, { 2 * MAX_DIM }>(z, out)
        }
    }

    #[inline]
    fn gs_in<S: Scalar, const K: usize>(&self, z: &[S], out: &mut [S]) {
        let (n, m) = (self.lay.n, self.lay.m);
        let xu = self.unscaled::<S, K>(z);
        self.p
            .path(&xu[..n], &xu[n..n + m], &mut out[..self.n_path]);
    }

    /// f, g and their Jacobians at node values `z` = (x, u) scaled, over the columns `cols`.
    pub fn node_lin_cols(&self, z: &[f64], cols: &[usize]) -> NodeLin {
        let (n, m, np) = (self.lay.n, self.lay.m, self.n_path);
        let nz = n + m;
        let mut f = vec![0.0; n];
        self.fs(z, &mut f);
        let mut g = vec![0.0; np];
        self.gs(z, &mut g);
        let mut jf = vec![0.0; n * nz];
        let mut jg = vec![0.0; np * nz];
        let mut zd = [Dual64::from(0.0); MAX_DIM];
        for (i, v) in z.iter().enumerate() {
            zd[i] = Dual64::from(*v);
        }
        let mut fd = [Dual64::from(0.0); MAX_DIM];
        let mut gd = [Dual64::from(0.0); MAX_PATH];
        for &c in cols {
            zd[c].eps = 1.0;
            self.fs(&zd[..nz], &mut fd);
            self.gs(&zd[..nz], &mut gd);
            zd[c].eps = 0.0;
            for r in 0..n {
                jf[r * nz + c] = fd[r].eps;
            }
            for r in 0..np {
                jg[r * nz + c] = gd[r].eps;
            }
        }
        NodeLin { f, jf, g, jg }
    }

    /// ∂²f/∂z_a∂z_b and ∂²g/∂z_a∂z_b at node values `z`, by one hyper-dual evaluation.
    pub fn second_derivative(&self, z: &[f64], a: usize, b: usize) -> (Vec<f64>, Vec<f64>) {
        let (n, m, np) = (self.lay.n, self.lay.m, self.n_path);
        let mut zd = [HyperDual64::from(0.0); MAX_DIM];
        for (i, v) in z.iter().enumerate() {
            zd[i] = HyperDual64::from(*v);
        }
        zd[a].eps1 = 1.0;
        zd[b].eps2 = 1.0;
        let mut fd = [HyperDual64::from(0.0); MAX_DIM];
        let mut gd = [HyperDual64::from(0.0); MAX_PATH];
        self.fs(&zd[..n + m], &mut fd);
        self.gs(&zd[..n + m], &mut gd);
        (
            fd[..n].iter().map(|d| d.eps1eps2).collect(),
            gd[..np].iter().map(|d| d.eps1eps2).collect(),
        )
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

    /// Linearisations at all nodes.
    pub fn linearize(&self, z: &[f64]) -> Vec<NodeLin> {
        (0..self.lay.nodes.len())
            .map(|node| self.node_lin_cols(self.node_z(z, node), &self.jac_cols))
            .collect()
    }

    /// The Lagrangian Hessian block of node `node` over `block_vars` + t_f (row-major),
    /// for multipliers `mu` (the node's defect multipliers, per state) and `zeta`
    /// (path multipliers), in Clarabel's sign convention L = f + yᵀc − zᵀg.
    pub fn node_hessian(
        &self,
        z: &[f64],
        node: usize,
        lin: &NodeLin,
        mu: &[f64],
        zeta: &[f64],
    ) -> Vec<f64> {
        let (n, m) = (self.lay.n, self.lay.m);
        let nz = n + m;
        let (j, _) = self.lay.nodes[node];
        let t = z[self.lay.t];
        let half = 0.5 * self.lay.frac[j];
        let bv = &self.block_vars;
        let nb = bv.len() + 1;
        let mut h = vec![0.0; nb * nb];
        let pos = |v: usize| bv.iter().position(|&b| b == v).unwrap();
        // One hyper-dual evaluation per pair with curvature, of f or g only where only that
        // one has it; the buffers are made once per node.
        let np = self.n_path;
        let mut zd: Vec<HyperDual64> = self
            .node_z(z, node)
            .iter()
            .map(|&v| HyperDual64::from(v))
            .collect();
        let mut fd = vec![HyperDual64::from(0.0); n];
        let mut gd = vec![HyperDual64::from(0.0); np];
        for (&(a, b), &(in_f, in_g)) in self.hess_pairs.iter().zip(&self.hess_parts) {
            zd[a].eps1 = 1.0;
            zd[b].eps2 = 1.0;
            let mut s = 0.0;
            if in_f {
                self.fs(&zd, &mut fd);
                for i in 0..n {
                    s -= half * t * mu[i] * fd[i].eps1eps2;
                }
            }
            if in_g {
                self.gs(&zd, &mut gd);
                for (zi, g) in zeta.iter().zip(&gd) {
                    s -= zi * g.eps1eps2;
                }
            }
            zd[a].eps1 = 0.0;
            zd[b].eps2 = 0.0;
            let (pa, pb) = (pos(a), pos(b));
            h[pa * nb + pb] = s;
            h[pb * nb + pa] = s;
        }
        // ∂²/∂t∂z of −(frac/2)·t·μᵀf = −(frac/2)·μᵀ ∂f/∂z.
        let tt = nb - 1;
        for (p, &c) in bv.iter().enumerate() {
            let mut s = 0.0;
            for i in 0..n {
                s -= half * mu[i] * lin.jf[i * nz + c];
            }
            h[p * nb + tt] = s;
            h[tt * nb + p] = s;
        }
        h
    }
}
