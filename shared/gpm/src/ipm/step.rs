//! The interior point's search direction: the Newton system's right-hand side for given
//! complementarity targets (gap × multiplier = target, per lower bound, upper bound and
//! slack), the slack and bound-multiplier steps that go with a solution, how far the
//! fraction-to-boundary rule lets a step go, and Mehrotra's predictor–corrector with its
//! adaptive barrier (`IpmSettings::adaptive_mu`, decision 0023).

use super::VarBound;

/// Lower bound of the adaptive barrier as a share of the larger of the primal and dual
/// infeasibility: without it μ fell to its minimum within four iterations of a coarse-mesh
/// solve still far from optimal, and the iterates then crept along the boundary (UAV2
/// T2→exit2 of the article: 87 → 196 iterations). 10⁻² was the best of 10⁻³…1 on the
/// article's legs (decision 0023, "Mehrotra").
pub(super) const MU_FLOOR_SHARE: f64 = 1e-2;

/// One iterate's complementarity pairs: the variables and their bounds with the bound
/// multipliers, the inequality slacks with theirs.
pub(super) struct Pairs<'a> {
    pub bounds: &'a [VarBound],
    pub z: &'a [f64],
    pub zl: &'a [f64],
    pub zu: &'a [f64],
    pub sl: &'a [f64],
    pub lam: &'a [f64],
    pub m_eq: usize,
}

/// Complementarity targets per lower bound, upper bound and slack.
pub(super) struct Targets {
    lo: Vec<f64>,
    hi: Vec<f64>,
    s: Vec<f64>,
}

/// A full search direction: the Newton system's solution (Δz, Δy, Δλ) and the slack and
/// bound-multiplier steps.
pub(super) struct Direction {
    pub sol: Vec<f64>,
    pub ds: Vec<f64>,
    pub dzl: Vec<f64>,
    pub dzu: Vec<f64>,
}

impl Direction {
    pub fn dz(&self) -> &[f64] {
        &self.sol[..self.dzl.len()]
    }
}

impl Targets {
    /// The barrier problem's: μ everywhere (0: the affine-scaling predictor).
    pub fn uniform(mu: f64, nvar: usize, m_in: usize) -> Targets {
        Targets {
            lo: vec![mu; nvar],
            hi: vec![mu; nvar],
            s: vec![mu; m_in],
        }
    }

    /// Mehrotra's corrector: μ less the predictor's second-order term Δgap·Δmultiplier.
    pub fn corrected(mu: f64, aff: &Direction, m_eq: usize) -> Targets {
        let nvar = aff.dzl.len();
        let dz = aff.dz();
        let dl = &aff.sol[nvar + m_eq..];
        Targets {
            lo: (0..nvar).map(|v| mu - dz[v] * aff.dzl[v]).collect(),
            hi: (0..nvar).map(|v| mu + dz[v] * aff.dzu[v]).collect(),
            s: aff.ds.iter().zip(dl).map(|(d, l)| mu - d * l).collect(),
        }
    }
}

/// How far `x + α dx` stays within τ of x's boundary at 0 (at most 1).
fn fraction(x: &[f64], dx: &[f64], tau: f64) -> f64 {
    x.iter().zip(dx).fold(1.0f64, |a, (x, d)| {
        if *d < 0.0 && *x > 0.0 {
            a.min(-tau * x / d)
        } else {
            a
        }
    })
}

impl Pairs<'_> {
    fn nvar(&self) -> usize {
        self.z.len()
    }

    fn lo_gap(&self) -> Vec<f64> {
        (0..self.nvar())
            .map(|v| self.bounds[v].lo.map_or(0.0, |l| self.z[v] - l))
            .collect()
    }

    fn hi_gap(&self) -> Vec<f64> {
        (0..self.nvar())
            .map(|v| self.bounds[v].hi.map_or(0.0, |h| h - self.z[v]))
            .collect()
    }

    /// The right-hand side for targets `t`: `minus_grad` = −(∇f + Aᵀ(y, λ)), `b_eq` the
    /// equality rows' values and `r_in` the inequality rows'.
    pub fn rhs(&self, minus_grad: &[f64], b_eq: &[f64], r_in: &[f64], t: &Targets) -> Vec<f64> {
        let (nvar, m_eq) = (self.nvar(), self.m_eq);
        let mut rhs = Vec::with_capacity(nvar + m_eq + r_in.len());
        rhs.extend((0..nvar).map(|v| {
            let b = self.bounds[v];
            minus_grad[v] + b.lo.map_or(0.0, |l| t.lo[v] / (self.z[v] - l))
                - b.hi.map_or(0.0, |h| t.hi[v] / (h - self.z[v]))
        }));
        rhs.extend_from_slice(b_eq);
        rhs.extend(
            r_in.iter()
                .zip(self.lam)
                .zip(&t.s)
                .map(|((r, l), ts)| r - ts / l),
        );
        rhs
    }

    /// The direction of a solution `sol` of the system for targets `t`.
    pub fn direction(&self, sol: Vec<f64>, t: &Targets) -> Direction {
        let nvar = self.nvar();
        let (z, zl, zu, sl, lam) = (self.z, self.zl, self.zu, self.sl, self.lam);
        let dz = &sol[..nvar];
        let dl = &sol[nvar + self.m_eq..];
        let ds = (0..sl.len())
            .map(|i| (t.s[i] - sl[i] * lam[i] - sl[i] * dl[i]) / lam[i])
            .collect();
        let dzl = (0..nvar)
            .map(|v| {
                self.bounds[v].lo.map_or(0.0, |l| {
                    t.lo[v] / (z[v] - l) - zl[v] - zl[v] / (z[v] - l) * dz[v]
                })
            })
            .collect();
        let dzu = (0..nvar)
            .map(|v| {
                self.bounds[v].hi.map_or(0.0, |h| {
                    t.hi[v] / (h - z[v]) - zu[v] + zu[v] / (h - z[v]) * dz[v]
                })
            })
            .collect();
        Direction { sol, ds, dzl, dzu }
    }

    /// The longest primal and dual steps along `d` the fraction-to-boundary rule (τ) allows.
    pub fn reach(&self, d: &Direction, tau: f64) -> (f64, f64) {
        let dz = d.dz();
        let mut primal = fraction(self.sl, &d.ds, tau);
        // The bounds' gaps z − l and h − z, which move by Δz and −Δz.
        for (v, (b, &dv)) in self.bounds.iter().zip(dz).enumerate() {
            if let Some(l) = b.lo {
                let g = self.z[v] - l;
                if dv < 0.0 && g > 0.0 {
                    primal = primal.min(-tau * g / dv);
                }
            }
            if let Some(h) = b.hi {
                let g = h - self.z[v];
                if dv > 0.0 && g > 0.0 {
                    primal = primal.min(tau * g / dv);
                }
            }
        }
        let dl = &d.sol[self.nvar() + self.m_eq..];
        let dual = fraction(self.lam, dl, tau)
            .min(fraction(self.zl, &d.dzl, tau))
            .min(fraction(self.zu, &d.dzu, tau));
        (primal, dual)
    }

    /// Mean complementarity now and after the steps (α_p, α_d) along `d`.
    fn mean_complementarity(&self, d: &Direction, ap: f64, ad: f64) -> (f64, f64) {
        let dz = d.dz();
        let dl = &d.sol[self.nvar() + self.m_eq..];
        let (lo, hi) = (self.lo_gap(), self.hi_gap());
        let (mut now, mut after, mut n) = (0.0, 0.0, 0usize);
        let mut add = |g: f64, dg: f64, m: f64, dm: f64| {
            now += g * m;
            after += (g + ap * dg) * (m + ad * dm);
            n += 1;
        };
        for i in 0..self.sl.len() {
            add(self.sl[i], d.ds[i], self.lam[i], dl[i]);
        }
        for v in 0..self.nvar() {
            if self.bounds[v].lo.is_some() {
                add(lo[v], dz[v], self.zl[v], d.dzl[v]);
            }
            if self.bounds[v].hi.is_some() {
                add(hi[v], -dz[v], self.zu[v], d.dzu[v]);
            }
        }
        let n = n.max(1) as f64;
        (now / n, after / n)
    }

    /// Mehrotra's barrier from the affine-scaling predictor `aff`: σ·μ_now with
    /// σ = (μ_aff/μ_now)³, at least `MU_FLOOR_SHARE` of the infeasibility `error`.
    pub fn adaptive_mu(&self, aff: &Direction, error: f64) -> f64 {
        let (ap, ad) = self.reach(aff, 1.0);
        let (now, after) = self.mean_complementarity(aff, ap, ad);
        let sigma = if now > 0.0 {
            (after / now).clamp(0.0, 1.0).powi(3)
        } else {
            0.0
        };
        (sigma * now).max(MU_FLOOR_SHARE * error)
    }
}
