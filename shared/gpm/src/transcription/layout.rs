//! The mesh of LG intervals and where each NLP variable lives: the layout of states,
//! controls, end states and t_f in the transcription's vector; the points between the
//! nodes where the polynomials are bounded too.

use crate::lg::LgInterval;

/// A mesh of LG intervals on [0, t_f]: each interval's share of t_f and its number of LG points.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub fractions: Vec<f64>,
    pub points: Vec<usize>,
}

impl Mesh {
    /// `intervals` equal intervals of `n` LG points each.
    pub fn uniform(intervals: usize, n: usize) -> Mesh {
        let k = intervals.max(1);
        Mesh {
            fractions: vec![1.0 / k as f64; k],
            points: vec![n.max(1); k],
        }
    }
    pub fn intervals(&self) -> usize {
        self.fractions.len()
    }
}

/// Where each variable lives in the NLP vector. Per interval j: X0 (n), then for each LG
/// node k = 1..N: X_k (n), U_k (m) — so a node's states and controls are contiguous and its
/// Hessian block is one dense square. After the intervals: the final state X_f (n) and t_f.
/// The end state of interval j is X0 of interval j+1 (continuity by construction).
#[derive(Debug, Clone)]
pub struct Layout {
    pub n: usize,
    pub m: usize,
    pub ivs: Vec<LgInterval>,
    pub frac: Vec<f64>,
    /// Start of interval j as a fraction of t_f.
    pub start: Vec<f64>,
    pub off: Vec<usize>,
    pub xf: usize,
    pub t: usize,
    pub nvar: usize,
    /// (interval, LG index 1..=N) for every collocation node.
    pub nodes: Vec<(usize, usize)>,
}

impl Layout {
    pub fn new(n: usize, m: usize, mesh: &Mesh) -> Layout {
        let total: f64 = mesh.fractions.iter().sum();
        let frac: Vec<f64> = mesh.fractions.iter().map(|f| f / total).collect();
        let mut start = Vec::with_capacity(frac.len());
        let mut acc = 0.0;
        for f in &frac {
            start.push(acc);
            acc += f;
        }
        let ivs: Vec<LgInterval> = mesh.points.iter().map(|&p| LgInterval::new(p)).collect();
        let mut off = Vec::with_capacity(ivs.len());
        let mut o = 0;
        let mut nodes = Vec::new();
        for (j, iv) in ivs.iter().enumerate() {
            off.push(o);
            o += n + iv.n * (n + m);
            for k in 1..=iv.n {
                nodes.push((j, k));
            }
        }
        Layout {
            n,
            m,
            ivs,
            frac,
            start,
            off,
            xf: o,
            t: o + n,
            nvar: o + n + 1,
            nodes,
        }
    }
    /// First index of the state at support point k (0..=N) of interval j.
    #[inline]
    pub fn x(&self, j: usize, k: usize) -> usize {
        if k == 0 {
            self.off[j]
        } else {
            self.off[j] + self.n + (k - 1) * (self.n + self.m)
        }
    }
    #[inline]
    pub fn u(&self, j: usize, k: usize) -> usize {
        self.x(j, k) + self.n
    }
    /// First index of the state at the end of interval j.
    #[inline]
    pub fn x_end(&self, j: usize) -> usize {
        if j + 1 < self.ivs.len() {
            self.off[j + 1]
        } else {
            self.xf
        }
    }
    /// Time of support point k of interval j as a fraction of t_f.
    pub fn node_fraction(&self, j: usize, k: usize) -> f64 {
        self.start[j] + self.frac[j] * (self.ivs[j].support[k] + 1.0) / 2.0
    }
    pub fn n_defect_rows(&self) -> usize {
        self.nodes.len() * self.n
    }
    pub fn n_quad_rows(&self) -> usize {
        self.ivs.len() * self.n
    }
}

/// A point τ of an interval that is not a node, with the Lagrange bases that evaluate the
/// state polynomial (support τ0..τN) and the control polynomial (τ1..τN) there.
#[derive(Debug, Clone)]
pub struct BetweenPoint {
    pub tau: f64,
    pub state: Vec<f64>,
    pub control: Vec<f64>,
}

/// The interval ends and `per_gap` evenly spaced points between consecutive support points
/// (τ0 = −1, the LG points, +1): where a polynomial that meets its bounds at the nodes
/// overshoots. With one point per gap α still left its bound by 2 % of its range between
/// them on the article's legs; with two, by at most 0.5 % (docs/decisions/0019).
pub fn between_points(iv: &LgInterval, per_gap: usize) -> Vec<BetweenPoint> {
    let mut s = iv.support.clone();
    s.push(1.0);
    let mut taus: Vec<f64> = s
        .windows(2)
        .flat_map(|w| {
            (1..=per_gap).map(move |i| w[0] + (w[1] - w[0]) * i as f64 / (per_gap + 1) as f64)
        })
        .collect();
    taus.push(-1.0);
    taus.push(1.0);
    taus.sort_by(f64::total_cmp);
    taus.into_iter()
        .map(|tau| BetweenPoint {
            tau,
            state: iv.state_basis(tau),
            control: iv.control_basis(tau),
        })
        .collect()
}
