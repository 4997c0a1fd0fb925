//! The transcription's derivatives at the nodes: the structural zeros of the Jacobian and
//! Hessian (probed once), the scaled dynamics and path functions, their Jacobians by dual
//! numbers and the Lagrangian's node blocks from the problem's closed form or by hyper-dual numbers.

use super::{MAX_DIM, MAX_PATH, NodeLin, SMALL_DIM, Transcription};
use crate::problem::{Bound, OcpProblem, Scalar};
use num_dual::{Dual64, DualSVec64, HyperDual64};

/// Width of the vector dual numbers that give a node's Jacobian in one evaluation.
const JACOBIAN_DUALS: usize = 12;
type JDual = DualSVec64<JACOBIAN_DUALS>;

impl<P: OcpProblem> Transcription<'_, P> {
    /// Finds the structural zeros of the Jacobian and Hessian by evaluating them at a few
    /// pseudo-random points inside the bounds: a derivative that vanishes at all of them is
    /// (almost surely) identically zero, and leaving it out keeps the QP sparse.
    pub(super) fn probe_structure(&mut self) {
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
        let n = self.lay.n;
        self.with_unscaled(z, |x, u| self.p.dynamics(x, u, &mut out[..n]));
        for i in 0..n {
            out[i] *= self.ts / self.sx[i];
        }
    }

    #[inline]
    pub fn gs<S: Scalar>(&self, z: &[S], out: &mut [S]) {
        if self.n_path == 0 {
            return;
        }
        self.with_unscaled(z, |x, u| self.p.path(x, u, &mut out[..self.n_path]));
    }

    /// Calls `f(x, u)` with the node's states and controls in physical units, in a stack
    /// buffer just large enough: these run once per node and per derivative pair, and
    /// zeroing 2 × MAX_DIM hyper-duals each time was 5 % of a leg's time.
    #[inline]
    fn with_unscaled<S: Scalar>(&self, z: &[S], f: impl FnOnce(&[S], &[S])) {
        if self.lay.n + self.lay.m <= SMALL_DIM {
            self.unscaled_in::<S, SMALL_DIM>(z, f)
        } else {
            self.unscaled_in::<S, { 2 * MAX_DIM }>(z, f)
        }
    }

    #[inline]
    fn unscaled_in<S: Scalar, const K: usize>(&self, z: &[S], f: impl FnOnce(&[S], &[S])) {
        let (n, m) = (self.lay.n, self.lay.m);
        let mut xu = [S::from(0.0); K];
        for i in 0..n {
            xu[i] = z[i] * self.sx[i];
        }
        for i in 0..m {
            xu[n + i] = z[n + i] * self.su[i];
        }
        f(&xu[..n], &xu[n..n + m]);
    }

    /// f, g and their Jacobians at node values `z` = (x, u) scaled, over the columns `cols`:
    /// by one evaluation over vector dual numbers when there are at most [`JACOBIAN_DUALS`]
    /// columns (the sines and cosines once per node instead of once per column: −1.8 % of
    /// the instructions on the article's legs 0 and 3), else one dual evaluation per column.
    pub fn node_lin_cols(&self, z: &[f64], cols: &[usize]) -> NodeLin {
        let (n, m, np) = (self.lay.n, self.lay.m, self.n_path);
        let nz = n + m;
        let mut f = vec![0.0; n];
        self.fs(z, &mut f);
        let mut g = vec![0.0; np];
        self.gs(z, &mut g);
        let mut jf = vec![0.0; n * nz];
        let mut jg = vec![0.0; np * nz];
        if cols.len() <= JACOBIAN_DUALS {
            self.jacobian_by_vector(z, cols, &mut jf, &mut jg);
        } else {
            self.jacobian_by_columns(z, cols, &mut jf, &mut jg);
        }
        NodeLin { f, jf, g, jg }
    }

    /// ∂f/∂z and ∂g/∂z over `cols` (at most [`JACOBIAN_DUALS`]) by one evaluation.
    fn jacobian_by_vector(&self, z: &[f64], cols: &[usize], jf: &mut [f64], jg: &mut [f64]) {
        let (n, np) = (self.lay.n, self.n_path);
        let nz = z.len();
        let mut zv: Vec<JDual> = z.iter().map(|&v| JDual::from_re(v)).collect();
        for (k, &c) in cols.iter().enumerate() {
            zv[c] = zv[c].derivative(k);
        }
        let mut fv = vec![JDual::from_re(0.0); n];
        let mut gv = vec![JDual::from_re(0.0); np];
        self.fs(&zv, &mut fv);
        self.gs(&zv, &mut gv);
        for (k, &c) in cols.iter().enumerate() {
            for r in 0..n {
                jf[r * nz + c] = fv[r].eps.0.as_ref().map_or(0.0, |e| e[k]);
            }
            for r in 0..np {
                jg[r * nz + c] = gv[r].eps.0.as_ref().map_or(0.0, |e| e[k]);
            }
        }
    }

    /// ∂f/∂z and ∂g/∂z over `cols` by one dual evaluation per column.
    fn jacobian_by_columns(&self, z: &[f64], cols: &[usize], jf: &mut [f64], jg: &mut [f64]) {
        let (n, np) = (self.lay.n, self.n_path);
        let nz = z.len();
        let mut zd: Vec<Dual64> = z.iter().map(|&v| Dual64::from(v)).collect();
        let mut fd = [Dual64::from(0.0); MAX_DIM];
        let mut gd = [Dual64::from(0.0); MAX_PATH];
        for &c in cols {
            zd[c].eps = 1.0;
            self.fs(&zd, &mut fd);
            self.gs(&zd, &mut gd);
            zd[c].eps = 0.0;
            for r in 0..n {
                jf[r * nz + c] = fd[r].eps;
            }
            for r in 0..np {
                jg[r * nz + c] = gd[r].eps;
            }
        }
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
        // one has it. The node's values are unscaled once (what `fs` and `gs` do per call):
        // a scaled variable's unit direction is its scale in physical units.
        let np = self.n_path;
        let scale = |c: usize| if c < n { self.sx[c] } else { self.su[c - n] };
        let mut xu: Vec<HyperDual64> = self
            .node_z(z, node)
            .iter()
            .enumerate()
            .map(|(c, &v)| HyperDual64::from(v * scale(c)))
            .collect();
        let mut fd = vec![HyperDual64::from(0.0); n];
        let mut gd = vec![HyperDual64::from(0.0); np];
        // The dynamics' part in closed form where the problem has one (weights in the scaled
        // defects' units); the hyper-dual evaluations of f are then skipped.
        let mut closed = vec![0.0; nz * nz];
        let has_closed = self.hess_parts.iter().any(|&(in_f, _)| in_f) && {
            let phys: Vec<f64> = xu.iter().map(|d| d.re).collect();
            let w: Vec<f64> = (0..n).map(|i| mu[i] * (self.ts / self.sx[i])).collect();
            self.p
                .dynamics_hessian(&phys[..n], &phys[n..], &w, &mut closed)
        };
        for (&(a, b), &(in_f, in_g)) in self.hess_pairs.iter().zip(&self.hess_parts) {
            let mut s = 0.0;
            if in_f && has_closed {
                s -= half * t * closed[a * nz + b] * scale(a) * scale(b);
            }
            if (in_f && !has_closed) || in_g {
                xu[a].eps1 = scale(a);
                xu[b].eps2 = scale(b);
                if in_f && !has_closed {
                    self.p.dynamics(&xu[..n], &xu[n..], &mut fd);
                    for i in 0..n {
                        s -= half * t * mu[i] * (fd[i].eps1eps2 * (self.ts / self.sx[i]));
                    }
                }
                if in_g {
                    self.p.path(&xu[..n], &xu[n..], &mut gd);
                    for (zi, g) in zeta.iter().zip(&gd) {
                        s -= zi * g.eps1eps2;
                    }
                }
                xu[a].eps1 = 0.0;
                xu[b].eps2 = 0.0;
            }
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

#[cfg(test)]
mod tests {
    use crate::aircraft_leg::{AircraftLeg, article_legs, straight_line_guess};
    use crate::transcription::{Mesh, Transcription};

    /// The one-evaluation Jacobian (vector duals) equals the per-column one entry by entry,
    /// over the probed columns, a subset of them and every column, at the first and a middle
    /// node of the article's first leg with a dome.
    #[test]
    fn vector_and_per_column_jacobians_agree() {
        let spec = article_legs().into_iter().next().expect("article legs");
        let leg = AircraftLeg {
            aircraft: spec.aircraft,
            start: spec.start,
            end: spec.end,
            obstacles: spec.obstacles.clone(),
            margin_m: 50.0,
        };
        let tr = Transcription::new(&leg, &Mesh::uniform(4, 5));
        let guess = straight_line_guess(&spec.start, &spec.end, spec.end.course);
        let z = tr.initial_point(&guess.to_guess(), guess.duration_s());
        let nz = tr.lay.n + tr.lay.m;
        let all: Vec<usize> = (0..nz).collect();
        let some: Vec<usize> = tr.jac_cols.iter().cloned().step_by(2).collect();
        for node in [0, tr.lay.nodes.len() / 2] {
            let zn = tr.node_z(&z, node);
            for cols in [&tr.jac_cols, &some, &all] {
                let np = tr.n_path;
                let (mut fa, mut ga) = (vec![0.0; tr.lay.n * nz], vec![0.0; np * nz]);
                let (mut fb, mut gb) = (fa.clone(), ga.clone());
                tr.jacobian_by_vector(zn, cols, &mut fa, &mut ga);
                tr.jacobian_by_columns(zn, cols, &mut fb, &mut gb);
                assert_eq!(fa, fb, "∂f/∂z at node {node} over {cols:?}");
                assert_eq!(ga, gb, "∂g/∂z at node {node} over {cols:?}");
                assert!(fa.iter().any(|v| *v != 0.0));
            }
        }
    }
}
