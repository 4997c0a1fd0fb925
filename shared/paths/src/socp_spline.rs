//! The obstacle-avoiding B-spline middle segment of a CBC path (the article's (14)–(15)):
//! control points that minimise length subject to clearance and curvature ≤ 1/R_h, solved
//! as a sequence of convex SOCPs with Clarabel. Each SOCP is a convex restriction of the
//! true problem around the current curve (clearance by tangent half-planes, speed by the
//! current tangent), so once a curve is feasible every later one stays feasible and the
//! length decreases. docs/paths.md derives the curvature bound.

use crate::bspline::Spline2;
use crate::geom::{Pose2, dist};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Point2, Vector2};

/// A keep-out disc in the horizontal plane (already inflated by the margin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre: Point2<f64>,
    pub radius: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineSettings {
    /// Samples per span at which length, clearance and curvature are imposed.
    pub samples_per_span: usize,
    /// Span length aimed for (m); the span count is clamped to [4, 200].
    pub span_length_m: f64,
    /// The curvature bound imposed is 1/(R_h · factor), a margin for between samples.
    pub radius_factor: f64,
    pub max_iterations: usize,
    /// Relative change of length below which the iteration stops.
    pub length_tolerance: f64,
}

impl Default for SplineSettings {
    fn default() -> Self {
        SplineSettings {
            samples_per_span: 3,
            span_length_m: 3000.0,
            radius_factor: 1.03,
            max_iterations: 12,
            length_tolerance: 5e-4,
        }
    }
}

/// An affine expression of the decision variables with 2D coefficients.
#[derive(Clone, Default)]
struct Affine2 {
    c: Vector2<f64>,
    terms: Vec<(usize, Vector2<f64>)>,
}

impl Affine2 {
    fn dot(&self, w: Vector2<f64>) -> (f64, Vec<(usize, f64)>) {
        (
            self.c.dot(&w),
            self.terms.iter().map(|(j, v)| (*j, v.dot(&w))).collect(),
        )
    }

    fn value(&self, z: &[f64]) -> Vector2<f64> {
        let mut p = self.c;
        for (j, v) in &self.terms {
            p += v * z[*j];
        }
        p
    }

    fn minus(&self, other: &Affine2) -> Affine2 {
        let mut terms = self.terms.clone();
        terms.extend(other.terms.iter().map(|(j, v)| (*j, -v)));
        Affine2 {
            c: self.c - other.c,
            terms,
        }
    }
}

/// The rows of `A z + s = b, s ∈ K` in triplet form.
#[derive(Default)]
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    /// Adds the row `s = b − a·z` (so `a·z ≤ b` in a non-negative block).
    /// Zero coefficients are kept: the sparsity pattern must not depend on the values.
    fn push(&mut self, b: f64, a: &[(usize, f64)]) {
        let r = self.b.len();
        for &(j, v) in a {
            self.i.push(r);
            self.j.push(j);
            self.v.push(v);
        }
        self.b.push(b);
    }

    /// Adds `s = e(z)` for an affine expression: rows with A = −coefficients, b = constant.
    fn push_expr(&mut self, c: f64, terms: &[(usize, f64)]) {
        let neg: Vec<(usize, f64)> = terms.iter().map(|(j, v)| (*j, -v)).collect();
        self.push(c, &neg);
    }
}

/// Plans the middle segment from `p1` to `p2` (courses fixed by the end arcs) around `discs`
/// with curvature ≤ 1/`r_h`, starting round the discs on `side` (+1 left, −1 right, 0 the
/// nearer side of each). `None` when no clear, curvature-bounded spline was found.
pub fn avoid(
    p1: &Pose2,
    p2: &Pose2,
    discs: &[Disc],
    r_h: f64,
    side: f64,
    settings: &SplineSettings,
) -> Option<Spline2> {
    let d = dist(p1.point(), p2.point());
    if d < 1.0 {
        return None;
    }
    // Scaled frame: origin at P1, unit = |P1P2|; points there are vectors from P1.
    let scale = d;
    let to_s = |p: Point2<f64>| (p - p1.point()) / scale;
    let from_s = |v: Vector2<f64>| p1.point() + v * scale;
    let t1 = p1.heading();
    let t2 = p2.heading();
    let q2 = to_s(p2.point());
    let discs_s: Vec<Disc> = discs
        .iter()
        .map(|c| Disc {
            centre: Point2::from(to_s(c.centre)),
            radius: c.radius / scale,
        })
        .collect();
    let r = r_h * settings.radius_factor / scale;

    let spans = ((d / settings.span_length_m).ceil() as usize).clamp(4, 200);
    let n_ctrl = spans + 3;
    let n_free = n_ctrl - 4; // control points 2..=spans
    let m = settings.samples_per_span * spans + 1;
    let basis = crate::bspline::CubicBasis::new(spans);
    let ia = 0usize;
    let ib = 1usize;
    let free = |k: usize, c: usize| 2 + 2 * (k - 2) + c;
    let n_shape = 2 + 2 * n_free;
    let i_tau = n_shape;
    let i_sigma = i_tau + (m - 1);
    let n_var = i_sigma + discs_s.len();

    // Affine expressions of a sample's position and derivatives in the variables.
    let affine = |w: &[f64; 4], first: usize| {
        let mut e = Affine2::default();
        for (r_, &wr) in w.iter().enumerate() {
            let k = first + r_;
            if wr == 0.0 {
                continue;
            }
            if k == 0 {
                // d0 = P1 = origin
            } else if k == 1 {
                e.terms.push((ia, t1 * wr));
            } else if k == n_ctrl - 2 {
                e.c += q2 * wr;
                e.terms.push((ib, t2 * -wr));
            } else if k == n_ctrl - 1 {
                e.c += q2 * wr;
            } else {
                e.terms.push((free(k, 0), Vector2::new(wr, 0.0)));
                e.terms.push((free(k, 1), Vector2::new(0.0, wr)));
            }
        }
        e
    };
    let us: Vec<f64> = (0..m)
        .map(|i| spans as f64 * i as f64 / (m - 1) as f64)
        .collect();
    let mut pos = Vec::with_capacity(m);
    let mut vel = Vec::with_capacity(m);
    let mut acc = Vec::with_capacity(m);
    for &u in &us {
        let b = basis.at(u);
        pos.push(affine(&b.n, b.first));
        vel.push(affine(&b.d1, b.first));
        acc.push(affine(&b.d2, b.first));
    }

    // First curve: control points evenly on the chord, moved sideways round each disc that
    // they come near, on the side given by `side` (+1 left of the chord, −1 right, 0: the
    // side away from the disc's centre). Sideways, not radially: a radial push moves points
    // along the chord and leaves the curve through the disc.
    let mut z = vec![0.0; n_var];
    z[ia] = 1.0 / (3.0 * spans as f64);
    z[ib] = z[ia];
    let ex = q2; // unit chord (scaled frame, |q2| = 1)
    let ey = Vector2::new(-ex.y, ex.x); // left of the chord
    for k in 2..=spans {
        let f = (k - 1) as f64 / (spans - 1) as f64;
        let a = t1 * z[ia];
        let b = q2 - t2 * z[ib];
        let p = a + (b - a) * f;
        let al = p.dot(&ex);
        let mut lat = p.dot(&ey);
        for c in &discs_s {
            let c_al = c.centre.coords.dot(&ex);
            let c_lat = c.centre.coords.dot(&ey);
            let reach = 1.3 * c.radius;
            let da = al - c_al;
            if da.abs() >= reach {
                continue;
            }
            let sgn = if side != 0.0 {
                side
            } else if c_lat > 0.0 {
                -1.0
            } else {
                1.0
            };
            let need = c_lat + sgn * (reach * reach - da * da).sqrt();
            if sgn * (need - lat) > 0.0 {
                lat = need;
            }
        }
        let q = ex * al + ey * lat;
        z[free(k, 0)] = q.x;
        z[free(k, 1)] = q.y;
    }
    let chord_normal = ey;

    let solver_settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(80)
        .tol_gap_abs(1e-6)
        .tol_gap_rel(1e-6)
        .tol_feas(1e-7)
        .iterative_refinement_enable(false)
        .presolve_enable(false)
        .build()
        .ok()?;
    let penalty = 100.0;
    let mut prev_len = f64::INFINITY;
    let mut prev_sigma = f64::INFINITY;
    let mut feasible = false;
    // The clearance rows (disc, sample) are fixed while the problem is reused, so that its
    // sparsity pattern holds and Clarabel's data can be updated in place (no new symbolic
    // factorisation); they are chosen again, with a new problem, when a sample outside the
    // set comes near a disc.
    let near_pairs = |pts: &[Point2<f64>]| -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        for (kd, c) in discs_s.iter().enumerate() {
            for (i, p) in pts.iter().enumerate() {
                if dist(*p, c.centre) <= 2.0 * c.radius + 0.1 {
                    v.push((kd, i));
                }
            }
        }
        v
    };
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let mut solver: Option<DefaultSolver> = None;
    let mut solver_reset = false;
    for iteration in 0..settings.max_iterations {
        let p_now: Vec<Point2<f64>> = pos.iter().map(|e| Point2::from(e.value(&z))).collect();
        if solver.is_none() {
            pairs = near_pairs(&p_now);
        }
        let v_now: Vec<Vector2<f64>> = vel.iter().map(|e| e.value(&z)).collect();
        let len_now: f64 = p_now.windows(2).map(|w| dist(w[0], w[1])).sum();
        let v_ref = 0.8 * len_now / spans as f64;

        let mut lin = Rows::default();
        // a, b ≥ 0 and σ ≥ 0.
        lin.push(0.0, &[(ia, -1.0)]);
        lin.push(0.0, &[(ib, -1.0)]);
        for k in 0..discs_s.len() {
            lin.push(0.0, &[(i_sigma + k, -1.0)]);
        }
        // Clearance: n·(p − c) + σ ≥ ρ, n the outward normal at the current point, for the
        // (disc, sample) pairs near each other (the others are checked after the solve).
        for &(kd, i) in &pairs {
            let c = &discs_s[kd];
            let n = (p_now[i] - c.centre)
                .try_normalize(1e-12)
                .unwrap_or(chord_normal);
            let (c0, mut terms) = pos[i].dot(n);
            terms.push((i_sigma + kd, 1.0));
            // g = c0 + terms·z − n·c − ρ ≥ 0
            lin.push_expr(c0 - n.dot(&c.centre.coords) - c.radius, &terms);
        }
        // Speed: t·p' ≥ v_ref, t the current unit tangent.
        for i in 0..m {
            let t = v_now[i].try_normalize(1e-12).unwrap_or(t1);
            let (c0, terms) = vel[i].dot(t);
            lin.push_expr(c0 - v_ref, &terms);
        }
        let n_lin = lin.b.len();
        let mut rows = lin;
        let mut cones = vec![SupportedConeT::NonnegativeConeT(n_lin)];
        // Length: τ_i ≥ ‖p_{i+1} − p_i‖.
        for i in 0..m - 1 {
            let dp = pos[i + 1].minus(&pos[i]);
            rows.push_expr(0.0, &[(i_tau + i, 1.0)]);
            let (cx, tx) = dp.dot(Vector2::x());
            rows.push_expr(cx, &tx);
            let (cy, ty) = dp.dot(Vector2::y());
            rows.push_expr(cy, &ty);
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        // Curvature: ‖p''‖ ≤ v_ref²/R, which with |p'| ≥ v_ref bounds κ by 1/R.
        for e in &acc {
            rows.push_expr(v_ref * v_ref / r, &[]);
            let (cx, tx) = e.dot(Vector2::x());
            rows.push_expr(cx, &tx);
            let (cy, ty) = e.dot(Vector2::y());
            rows.push_expr(cy, &ty);
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let n_rows = rows.b.len();
        let a = CscMatrix::new_from_triplets(n_rows, n_var, rows.i, rows.j, rows.v);
        let reused = match solver.as_mut() {
            Some(sv) => sv.update_A(&a.nzval).is_ok() && sv.update_b(&rows.b).is_ok(),
            None => false,
        };
        if !reused {
            let mut q = vec![0.0; n_var];
            for qi in q.iter_mut().skip(i_tau).take(m - 1) {
                *qi = 1.0;
            }
            for qi in q.iter_mut().skip(i_sigma) {
                *qi = penalty;
            }
            let p = CscMatrix::zeros((n_var, n_var));
            solver = Some(
                DefaultSolver::new(&p, &q, &a, &rows.b, &cones, solver_settings.clone()).ok()?,
            );
        }
        let sv = solver.as_mut().expect("set above");
        sv.solve();
        match sv.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            _ => return None,
        }
        z.copy_from_slice(&sv.solution.x);
        let sigma_max = z[i_sigma..].iter().fold(0.0f64, |a, &b| a.max(b));
        let len: f64 = z[i_tau..i_sigma].iter().sum();
        let converged = (prev_len - len).abs() <= settings.length_tolerance * len;
        prev_len = len;
        let p_new: Vec<Point2<f64>> = pos.iter().map(|e| Point2::from(e.value(&z))).collect();
        let clear = p_new.iter().all(|p| {
            discs_s
                .iter()
                .all(|c| dist(*p, c.centre) >= c.radius * (1.0 - 1e-9))
        });
        if near_pairs(&p_new).iter().any(|pr| !pairs.contains(pr)) {
            solver_reset = true;
        }
        feasible = sigma_max <= 1e-7 && clear;
        if feasible && converged {
            break;
        }
        // A violation that has stopped shrinking will not vanish: this start is stuck.
        if !feasible && iteration >= 2 && sigma_max > 0.7 * prev_sigma {
            return None;
        }
        prev_sigma = sigma_max;
        if solver_reset {
            solver = None;
            solver_reset = false;
        }
    }
    if !feasible {
        return None;
    }
    // Control points in metres.
    let mut ctrl = Vec::with_capacity(n_ctrl);
    ctrl.push(p1.point());
    ctrl.push(from_s(t1 * z[ia]));
    for k in 2..=spans {
        ctrl.push(from_s(Vector2::new(z[free(k, 0)], z[free(k, 1)])));
    }
    ctrl.push(from_s(q2 - t2 * z[ib]));
    ctrl.push(p2.point());
    let spline = Spline2::new(ctrl);
    // Curvature on a dense grid: the SOCP imposed it only at the samples.
    let dense = 32 * spans;
    let kmax = 1.0 / r_h;
    for k in 0..=dense {
        let u = spans as f64 * k as f64 / dense as f64;
        let (_, d1, _) = spline.eval(u);
        if d1.norm() < 1e-9 || spline.curvature(u).abs() > kmax * (1.0 + 1e-9) {
            return None;
        }
    }
    Some(spline)
}
