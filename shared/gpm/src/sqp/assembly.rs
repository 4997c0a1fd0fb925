//! Problem assembly: the NLP's starting point from a guess, and the QP of an iterate
//! (linearised defects, end states and path rows, the node-block Hessian made PSD, bound
//! rows, elastic slacks) with stable identities of its inequality rows.

use super::qp::{Qp, Triplets};
use super::{Guess, Iterate, SqpSettings, interp};
use crate::problem::OcpProblem;
use crate::transcription::{NodeLin, Transcription};

impl<'a, P: OcpProblem> Transcription<'a, P> {
    /// Scaled NLP vector from a guess: interpolated, clamped into the bounds, fixed values set.
    pub fn initial_point(&self, g: &Guess, tf_guess: f64) -> Vec<f64> {
        let lay = &self.lay;
        let (n, m) = (lay.n, lay.m);
        let mut z = vec![0.0; lay.nvar];
        let t0 = g.t[0];
        let tf = tf_guess;
        let span = (g.t[g.t.len() - 1] - t0).max(1e-300);
        let put_x = |z: &mut Vec<f64>, at: usize, frac: f64| {
            let x = interp(&g.t, &g.x, t0 + frac * span);
            for i in 0..n {
                z[at + i] = x[i] / self.sx[i];
            }
        };
        for (j, iv) in lay.ivs.iter().enumerate() {
            for k in 0..=iv.n {
                let fr = lay.node_fraction(j, k);
                put_x(&mut z, lay.x(j, k), fr);
                if k > 0 {
                    let u = match &g.u {
                        Some(u) => interp(&g.t, u, t0 + fr * span),
                        None => vec![0.0; m],
                    };
                    for i in 0..m {
                        z[lay.u(j, k) + i] = u[i] / self.su[i];
                    }
                }
            }
        }
        put_x(&mut z, lay.xf, 1.0);
        z[lay.t] = tf / self.ts;
        for (v, b) in z.iter_mut().zip(&self.bounds) {
            *v = b.clamp(*v);
        }
        z
    }

    pub(super) fn build_qp(
        &self,
        it: &Iterate,
        lins: &[NodeLin],
        res: &crate::transcription::Residuals,
        s: &SqpSettings,
        elastic: bool,
    ) -> (Qp, Vec<usize>, Vec<u64>) {
        let p = self.lagrangian_hessian(
            &it.z,
            &it.y,
            &it.zp,
            lins,
            Some((s.hessian_clip_rel, s.mirror_negative_curvature)),
            s.hessian_reg,
        );
        let rows =
            self.constraint_rows(&it.z, lins, res, s.between_margin, Some(s.tf_trust), false);
        let n_eq_nl = self.lay.n_defect_rows() + self.lay.n_quad_rows();
        let ConstraintRows {
            mut a,
            mut b,
            m_eq,
            path_rows,
            between_ids,
        } = rows;
        let mut row = b.len();
        let mut q = self.objective_gradient(&it.z);
        let mut nv = self.lay.nvar;
        if elastic {
            // Slacks: c + JΔ + p − n = 0 on the nonlinear equality rows and
            // g + GΔ + p ≥ 0 on the path rows, all slacks ≥ 0 at an ℓ1 price.
            let mut slack_rows = Vec::new();
            for r in 0..n_eq_nl {
                a.push(r, nv, 1.0);
                a.push(r, nv + 1, -1.0);
                slack_rows.push(nv);
                slack_rows.push(nv + 1);
                nv += 2;
            }
            for pr in 0..path_rows.len() {
                a.push(m_eq + pr, nv, -1.0);
                slack_rows.push(nv);
                nv += 1;
            }
            for &sv in &slack_rows {
                a.push(row, sv, -1.0);
                b.push(0.0);
                row += 1;
            }
            q.resize(nv, s.elastic_penalty);
        }
        let m_in = row - m_eq;
        (
            Qp {
                p,
                q,
                a,
                b,
                m_eq,
                m_in,
                nvar: nv,
            },
            path_rows,
            between_ids,
        )
    }

    /// The Lagrangian Hessian L = f + yᵀc − zpᵀg over the NLP's variables, upper triangle as
    /// triplets in a fixed order: the node blocks (each made positive semidefinite when
    /// `psd` = (clip, mirror) says how, `crate::eigen::project_psd`), plus `diag` and the
    /// control penalty's curvature on the diagonal. `y`: the defect (and end-state)
    /// multipliers; `zp`: every path constraint's, node-major.
    pub(crate) fn lagrangian_hessian(
        &self,
        z: &[f64],
        y: &[f64],
        zp: &[f64],
        lins: &[NodeLin],
        psd: Option<(f64, bool)>,
        diag: f64,
    ) -> Triplets {
        let lay = &self.lay;
        let (n, np) = (lay.n, self.n_path);
        let nvar = lay.nvar;
        let bv = &self.block_vars;
        let nb = bv.len() + 1;
        let mut p = Triplets::with_capacity(lay.nodes.len() * nb * (nb + 1) / 2 + nvar);
        let mut zeta = vec![0.0; np];
        let mut mu = vec![0.0; n];
        for (node, &(j, k)) in lay.nodes.iter().enumerate() {
            // The end-state rows are linear: only the defects carry curvature.
            mu.copy_from_slice(&y[node * n..(node + 1) * n]);
            zeta.copy_from_slice(&zp[node * np..(node + 1) * np]);
            let mut h = self.node_hessian(z, node, &lins[node], &mu, &zeta);
            if let Some((clip, mirror)) = psd {
                crate::eigen::project_psd(&mut h, nb, clip, mirror);
            }
            let base = lay.x(j, k);
            for a in 0..nb {
                let ga = if a + 1 == nb { lay.t } else { base + bv[a] };
                for b in a..nb {
                    let gb = if b + 1 == nb { lay.t } else { base + bv[b] };
                    p.push(ga.min(gb), ga.max(gb), h[a * nb + b]);
                }
            }
        }
        for v in 0..nvar {
            p.push(v, v, diag + 2.0 * self.quad_obj[v]);
        }
        p
    }

    /// The constraint rows of an iterate in the QP's form AΔ + s = b: first the equality
    /// rows (defects, end states, fixed variables; b = −c), then the inequality rows
    /// r(z) + ∇rᵀΔ ≥ 0 as −∇rᵀΔ + s = r(z): path rows (those the problem calls relevant or
    /// that are violated; with `all_paths` every one), the polynomials' bounds between the nodes (where within
    /// `between_margin` of the range from a bound; +∞: all, negative: none), and, with
    /// `bound_rows` = Some(t_f trust share), every variable's bounds (t_f's also within the
    /// trust share of t_f).
    pub(crate) fn constraint_rows(
        &self,
        z: &[f64],
        lins: &[NodeLin],
        res: &crate::transcription::Residuals,
        between_margin: f64,
        bound_rows: Option<f64>,
        all_paths: bool,
    ) -> ConstraintRows {
        let lay = &self.lay;
        let (n, m, np) = (lay.n, lay.m, self.n_path);
        let nz = n + m;
        let t = z[lay.t];
        let nvar = lay.nvar;
        let q0 = lay.n_defect_rows();
        let n_eq_nl = q0 + lay.n_quad_rows();
        let (nnz, nrows) = self.rows_size.get();
        let mut a = Triplets::with_capacity(nnz);
        let mut b = Vec::with_capacity(nrows);
        for (node, &(j, k)) in lay.nodes.iter().enumerate() {
            let iv = &lay.ivs[j];
            let half = 0.5 * lay.frac[j];
            let lin = &lins[node];
            let base = lay.x(j, k);
            let mut pat = self.jf_pat.iter().peekable();
            for i in 0..n {
                let r = node * n + i;
                for l in 0..=iv.n {
                    a.push(r, lay.x(j, l) + i, iv.d(k, l));
                }
                while let Some(&&(ri, c)) = pat.peek() {
                    if ri != i {
                        break;
                    }
                    a.push(r, base + c, -half * t * lin.jf[i * nz + c]);
                    pat.next();
                }
                a.push(r, lay.t, -half * lin.f[i]);
                b.push(-res.eq[r]);
            }
        }
        for (j, iv) in lay.ivs.iter().enumerate() {
            for i in 0..n {
                let r = q0 + j * n + i;
                a.push(r, lay.x_end(j) + i, 1.0);
                for l in 0..=iv.n {
                    a.push(r, lay.x(j, l) + i, -iv.end[l]);
                }
                b.push(-res.eq[r]);
            }
        }
        let mut row = n_eq_nl;
        for v in 0..nvar {
            let bd = self.bounds[v];
            if bd.lo == bd.hi {
                a.push(row, v, 1.0);
                b.push(bd.lo - z[v]);
                row += 1;
            }
        }
        let m_eq = row;
        // Path rows for the nodes where the problem says they matter.
        let mut path_rows = Vec::with_capacity(lay.nodes.len() * np);
        let mut xphys = vec![0.0; n];
        for (node, &(j, k)) in lay.nodes.iter().enumerate() {
            let lin = &lins[node];
            let base = lay.x(j, k);
            for ((xp, zi), sxi) in xphys.iter_mut().zip(&z[base..base + n]).zip(&self.sx) {
                *xp = zi * sxi;
            }
            for i in 0..np {
                let gi = node * np + i;
                if !all_paths && !self.p.path_relevant(i, &xphys) && res.path[gi] > 0.0 {
                    continue;
                }
                for &(ri, c) in self.jg_pat.iter().filter(|(ri, _)| *ri == i) {
                    a.push(row, base + c, -lin.jg[ri * nz + c]);
                }
                b.push(res.path[gi]);
                path_rows.push(gi);
                row += 1;
            }
        }
        // Bounds of the polynomials between the nodes, rows only where the value is near a
        // bound (linear rows: each QP step meets them exactly).
        let mut between_ids = Vec::new();
        let mut terms: Vec<(usize, f64)> = Vec::new();
        if between_margin >= 0.0 {
            for (j, pts) in self.between.iter().enumerate() {
                for (pi, pt) in pts.iter().enumerate() {
                    for var in (0..n + m).filter(|&v| self.between_vars[v]) {
                        // τ = −1 is the support point X0 itself, bounded as a variable.
                        if var < n && pt.tau == -1.0 {
                            continue;
                        }
                        terms.clear();
                        let bd = if var < n {
                            let t = pt.state.iter().enumerate();
                            terms.extend(t.map(|(l, w)| (lay.x(j, l) + var, *w)));
                            self.bounds[lay.x(j, 1) + var]
                        } else {
                            let (i, t) = (var - n, pt.control.iter().enumerate());
                            terms.extend(t.map(|(k, w)| (lay.u(j, k + 1) + i, *w)));
                            self.bounds[lay.u(j, 1) + i]
                        };
                        let range = bd.hi - bd.lo;
                        if !range.is_finite() {
                            continue;
                        }
                        let v: f64 = terms.iter().map(|&(c, w)| w * z[c]).sum();
                        let id = (1u64 << 61) | ((((j * 64 + pi) * 64 + var) as u64) << 1);
                        // Upper then lower bound: sign·(value) ≤ slack.
                        for (sign, slack, tag) in [(1.0, bd.hi - v, 1), (-1.0, v - bd.lo, 0)] {
                            if slack <= between_margin * range {
                                for &(c, w) in &terms {
                                    a.push(row, c, sign * w);
                                }
                                b.push(slack);
                                between_ids.push(id | tag);
                                row += 1;
                            }
                        }
                    }
                }
            }
        }
        if let Some(tf_trust) = bound_rows {
            for v in 0..nvar {
                let bd = self.bounds[v];
                if bd.lo == bd.hi {
                    continue;
                }
                let (mut lo, mut hi) = (bd.lo - z[v], bd.hi - z[v]);
                if v == lay.t {
                    lo = lo.max(-tf_trust * t);
                    hi = hi.min(tf_trust * t);
                }
                if lo.is_finite() {
                    a.push(row, v, -1.0);
                    b.push(-lo);
                    row += 1;
                }
                if hi.is_finite() {
                    a.push(row, v, 1.0);
                    b.push(hi);
                    row += 1;
                }
            }
        }
        debug_assert_eq!(row, b.len());
        self.rows_size.set((a.v.len(), b.len()));
        ConstraintRows {
            a,
            b,
            m_eq,
            path_rows,
            between_ids,
        }
    }
}

/// The constraint rows of an iterate ([`Transcription::constraint_rows`]).
pub(crate) struct ConstraintRows {
    pub a: Triplets,
    pub b: Vec<f64>,
    /// Equality rows first, this many.
    pub m_eq: usize,
    /// The path constraint (node-major index) of each path row, in order.
    pub path_rows: Vec<usize>,
    pub between_ids: Vec<u64>,
}

impl<'a, P: OcpProblem> Transcription<'a, P> {
    /// Identities of a QP's inequality rows in `build_qp`'s order (path rows, then per
    /// variable its lower and upper bound row), stable across QPs whose row sets differ.
    pub(super) fn ineq_ids(&self, path_rows: &[usize], between_ids: &[u64]) -> Vec<u64> {
        let mut ids: Vec<u64> = path_rows.iter().map(|&g| (1u64 << 62) | g as u64).collect();
        ids.extend_from_slice(between_ids);
        for v in 0..self.lay.nvar {
            let bd = self.bounds[v];
            if bd.lo == bd.hi {
                continue;
            }
            if bd.lo.is_finite() || v == self.lay.t {
                ids.push((v as u64) << 1);
            }
            if bd.hi.is_finite() || v == self.lay.t {
                ids.push(((v as u64) << 1) | 1);
            }
        }
        ids
    }
}
