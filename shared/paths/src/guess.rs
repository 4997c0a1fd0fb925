//! Initial guesses for the GPM stage (docs/specification.md stage 3, the article's section 6.3): time
//! series of the state [x, y, h, V, γ, ψ, α, μ] built from a path. SI (straight line), BI
//! (a B-spline between the boundary states, no Dubins arcs), VI (the straight line lifted
//! over the domes in its vertical section, smoothed), CI (the CBC path fitted by polynomials
//! whose order depends on the case, as the article does) and CR (the CBC path resampled
//! without a fit, to compare with CI). μ = 0 in every guess, as in the article.

use crate::bspline::Spline2;
use crate::cbc::{PlannedPath, plan};
use crate::geom::Pose2;
use crate::horizontal::{HorizontalPath, Piece};
use crate::path3d::Path3;
use crate::socp_spline::{self, Disc, SplineSettings};
use nalgebra::{Point2, Point3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;
use uavmp_model::{Aircraft, Obstacle, StateRad, air_density};

/// Which initial guess.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GuessKind {
    Si,
    Bi,
    Vi,
    Ci,
    /// The CBC path resampled at the guess times, without the polynomial fit.
    Cr,
}

impl GuessKind {
    pub const ALL: [GuessKind; 5] = [
        GuessKind::Si,
        GuessKind::Bi,
        GuessKind::Vi,
        GuessKind::Ci,
        GuessKind::Cr,
    ];

    pub fn name(self) -> &'static str {
        match self {
            GuessKind::Si => "si",
            GuessKind::Bi => "bi",
            GuessKind::Vi => "vi",
            GuessKind::Ci => "ci",
            GuessKind::Cr => "cr",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        GuessKind::ALL
            .into_iter()
            .find(|k| k.name() == s.to_ascii_lowercase())
    }
}

/// A guess: states at times from 0, and the length of the path it follows.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedGuess {
    pub kind: GuessKind,
    pub t_s: Vec<f64>,
    pub states: Vec<[f64; 8]>,
    /// Length (m) of the path the guess follows: the estimate the article's Figure 11 compares.
    pub length_m: f64,
    /// For CI: the polynomial order used; 0 otherwise.
    pub fit_order: usize,
}

impl TimedGuess {
    pub fn duration_s(&self) -> f64 {
        *self.t_s.last().unwrap_or(&0.0)
    }
}

/// Number of samples of a guess.
const SAMPLES: usize = 121;

/// α that holds level flight at speed `v` and altitude `h` (lift = weight), within bounds.
fn trim_alpha(ac: &Aircraft, v: f64, h: f64, gamma: f64) -> f64 {
    let q = 0.5 * air_density(h) * v * v;
    let cl = ac.mass_kg * ac.gravity_mps2 * gamma.cos() / (q * ac.wing_area_m2);
    ((cl - ac.cl0) / ac.cl_alpha).clamp(ac.alpha_min_rad, ac.alpha_max_rad)
}

/// Samples a 3D path into a timed guess: speed linear in distance from the start speed to
/// the end speed, time from ds/V, course unwrapped along the path, α at trim, μ = 0.
fn from_path(
    kind: GuessKind,
    path: &Path3,
    from: &StateRad,
    to: &StateRad,
    ac: &Aircraft,
) -> TimedGuess {
    let l = path.length_h();
    let mut t_s = Vec::with_capacity(SAMPLES);
    let mut states = Vec::with_capacity(SAMPLES);
    let mut t = 0.0;
    let mut prev: Option<([f64; 3], f64, f64)> = None;
    let mut course_prev = from.course;
    let len3 = path.length_3d().max(1e-9);
    let mut s3 = 0.0;
    for k in 0..SAMPLES {
        let q = path.point_at(l * k as f64 / (SAMPLES - 1) as f64);
        if let Some((p, _, v_prev)) = prev {
            let d = nalgebra::distance(&Point3::from(q.p), &Point3::from(p));
            s3 += d;
            let v = from.v + (to.v - from.v) * (s3 / len3).min(1.0);
            t += d / (0.5 * (v + v_prev));
        }
        // Unwrap: the course moves continuously along the path.
        let course = course_prev + crate::geom::wrap_pi(q.course - course_prev);
        course_prev = course;
        let v = from.v + (to.v - from.v) * (s3 / len3).min(1.0);
        t_s.push(t);
        states.push([
            q.p[0],
            q.p[1],
            q.p[2],
            v,
            q.pitch,
            course,
            trim_alpha(ac, v, q.p[2], q.pitch),
            0.0,
        ]);
        prev = Some((q.p, t, v));
    }
    TimedGuess {
        kind,
        t_s,
        states,
        length_m: path.length_3d(),
        fit_order: 0,
    }
}

fn discs_at(obstacles: &[Obstacle], h: f64) -> Vec<Disc> {
    obstacles
        .iter()
        .filter_map(|o| {
            let r = o.keep_out_radius(h);
            (r > 0.0).then(|| Disc {
                centre: Point2::new(o.x_m, o.y_m),
                radius: r + crate::cbc::SPLINE_MARGIN_M,
            })
        })
        .collect()
}

/// SI: the straight line between the boundary states, course turning linearly (the
/// shorter way), speed and altitude linear.
pub fn straight(from: &StateRad, to: &StateRad, ac: &Aircraft) -> TimedGuess {
    let d = ((to.x - from.x).powi(2) + (to.y - from.y).powi(2) + (to.h - from.h).powi(2)).sqrt();
    let end_course = from.course + crate::geom::wrap_pi(to.course - from.course);
    let v_mean = 0.5 * (from.v + to.v);
    let tf = d / v_mean;
    let gamma = (to.h - from.h).atan2((to.x - from.x).hypot(to.y - from.y));
    let mut t_s = Vec::with_capacity(SAMPLES);
    let mut states = Vec::with_capacity(SAMPLES);
    for k in 0..SAMPLES {
        let f = k as f64 / (SAMPLES - 1) as f64;
        let lerp = |a: f64, b: f64| a + f * (b - a);
        let (h, v) = (lerp(from.h, to.h), lerp(from.v, to.v));
        t_s.push(f * tf);
        states.push([
            lerp(from.x, to.x),
            lerp(from.y, to.y),
            h,
            v,
            gamma,
            lerp(from.course, end_course),
            trim_alpha(ac, v, h, gamma),
            0.0,
        ]);
    }
    TimedGuess {
        kind: GuessKind::Si,
        t_s,
        states,
        length_m: d,
        fit_order: 0,
    }
}

/// BI: one B-spline from the start pose to the end pose, no Dubins arcs: the curvature- and
/// obstacle-constrained SOCP spline when it exists, else the plain cubic with end tangents
/// a third of the distance long (which may turn tighter than R_h or cross a dome).
pub fn bspline(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
) -> TimedGuess {
    let (p0, p1) = (
        Pose2::new(from.x, from.y, from.course),
        Pose2::new(to.x, to.y, to.course),
    );
    let h_low = from.h.min(to.h) - 200.0;
    let discs = discs_at(obstacles, h_low);
    let spline = socp_spline::avoid(&p0, &p1, &discs, ac.r_h_m, 0.0, &SplineSettings::default())
        .unwrap_or_else(|| {
            let d = crate::geom::dist(p0.point(), p1.point()) / 3.0;
            Spline2::new(vec![
                p0.point(),
                p0.point() + p0.heading() * d,
                p1.point() - p1.heading() * d,
                p1.point(),
            ])
        });
    let h = HorizontalPath {
        pieces: vec![Piece::Spline(Arc::new(spline))],
    };
    match Path3::build(h.clone(), from, to, ac.r_v_m, ac.pitch_max_rad) {
        Some(p) => from_path(GuessKind::Bi, &p, from, to, ac),
        // Too steep for the spline's length: keep the horizontal spline with a straight climb.
        None => {
            let mut g = straight(from, to, ac);
            g.kind = GuessKind::Bi;
            g
        }
    }
}

/// VI: the straight line in plan view; in its vertical section the altitude is raised
/// piecewise-linearly over every dome it crosses (dome surface + 100 m), then smoothed by a
/// moving average over ~5 % of the leg, within the altitude bounds.
pub fn vertical_section(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
) -> TimedGuess {
    let mut g = straight(from, to, ac);
    g.kind = GuessKind::Vi;
    let n = g.states.len();
    let raw: Vec<f64> = g
        .states
        .iter()
        .map(|s| {
            let mut h = s[2];
            for o in obstacles {
                let dh2 = (s[0] - o.x_m).powi(2) + (s[1] - o.y_m).powi(2);
                let r2 = o.radius_m * o.radius_m;
                if dh2 < r2 {
                    h = h.max(o.z_m + (r2 - dh2).sqrt() + 100.0);
                }
            }
            h
        })
        .collect();
    let w = (n / 40).max(1);
    let mut smooth: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(w), (i + w).min(n - 1));
            raw[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    // Smoothing must not cut into a dome: keep the raised line where it is higher.
    for (s, r) in smooth.iter_mut().zip(&raw) {
        *s = s.max(*r).clamp(ac.h_min_m, ac.h_max_m);
    }
    smooth[0] = from.h;
    smooth[n - 1] = to.h;
    let mut length = 0.0;
    let mut t = 0.0;
    for i in 0..n {
        if i > 0 {
            let (a, b) = (&g.states[i - 1], &g.states[i]);
            let ds = (b[0] - a[0]).hypot(b[1] - a[1]);
            let dz = smooth[i] - smooth[i - 1];
            let d = ds.hypot(dz);
            length += d;
            t += d / (0.5 * (a[3] + b[3]));
            g.states[i][4] = dz
                .atan2(ds.max(1e-9))
                .clamp(-ac.pitch_max_rad, ac.pitch_max_rad);
        }
        g.t_s[i] = t;
        g.states[i][2] = smooth[i];
    }
    g.states[0][4] = from.pitch;
    g.states[n - 1][4] = to.pitch;
    g.length_m = length;
    g
}

/// The article's cases for CI's polynomial order: both end arcs acute, one obtuse, an
/// obstacle in the way.
pub fn ci_order(path: &PlannedPath) -> usize {
    if path.avoids_obstacles {
        return 9;
    }
    let turns = end_arc_turns(path);
    if turns.iter().any(|&a| a > FRAC_PI_2) {
        7
    } else {
        5
    }
}

/// Turn angles (rad) of the first and last arcs of a path (helix turns excluded).
pub fn end_arc_turns(path: &PlannedPath) -> [f64; 2] {
    let pieces = &path.path.horizontal.pieces;
    let angle = |p: Option<&Piece>| match p {
        Some(Piece::Arc { radius, length, .. }) => (length / radius) % (2.0 * PI),
        _ => 0.0,
    };
    [angle(pieces.first()), angle(pieces.last())]
}

/// CR: the CBC path resampled.
pub fn cbc_resampled(
    path: &PlannedPath,
    from: &StateRad,
    to: &StateRad,
    ac: &Aircraft,
) -> TimedGuess {
    from_path(GuessKind::Cr, &path.path, from, to, ac)
}

/// CI: the CBC path's states fitted, each separately, by a least-squares polynomial in time
/// of the case's order (`ci_order`), evaluated at the same times.
pub fn cbc_fitted(path: &PlannedPath, from: &StateRad, to: &StateRad, ac: &Aircraft) -> TimedGuess {
    let mut g = from_path(GuessKind::Ci, &path.path, from, to, ac);
    let order = ci_order(path);
    let tf = g.duration_s().max(1e-9);
    let tau: Vec<f64> = g.t_s.iter().map(|t| 2.0 * t / tf - 1.0).collect();
    for k in [0, 1, 2, 3, 4, 5] {
        let y: Vec<f64> = g.states.iter().map(|s| s[k]).collect();
        let fit = chebyshev_fit(&tau, &y, order);
        for (s, &x) in g.states.iter_mut().zip(&tau) {
            s[k] = chebyshev_eval(&fit, x);
        }
    }
    for s in g.states.iter_mut() {
        s[2] = s[2].clamp(ac.h_min_m, ac.h_max_m);
        s[3] = s[3].clamp(ac.speed_min_mps, ac.speed_max_mps);
        s[4] = s[4].clamp(-ac.pitch_max_rad, ac.pitch_max_rad);
        s[6] = trim_alpha(ac, s[3], s[2], s[4]);
    }
    g.fit_order = order;
    g
}

/// Least-squares coefficients of a Chebyshev series of degree `order` (normal equations,
/// Cholesky; the Chebyshev basis keeps them well conditioned on [−1, 1]).
fn chebyshev_fit(x: &[f64], y: &[f64], order: usize) -> Vec<f64> {
    let n = order + 1;
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    let mut row = vec![0.0; n];
    for (&xi, &yi) in x.iter().zip(y) {
        chebyshev_row(xi, &mut row);
        for i in 0..n {
            b[i] += row[i] * yi;
            for j in 0..n {
                a[i * n + j] += row[i] * row[j];
            }
        }
    }
    // Cholesky A = L Lᵀ, then two triangular solves.
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.max(1e-300).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    b
}

fn chebyshev_row(x: f64, row: &mut [f64]) {
    row[0] = 1.0;
    if row.len() > 1 {
        row[1] = x;
    }
    for k in 2..row.len() {
        row[k] = 2.0 * x * row[k - 1] - row[k - 2];
    }
}

fn chebyshev_eval(c: &[f64], x: f64) -> f64 {
    let mut row = vec![0.0; c.len()];
    chebyshev_row(x, &mut row);
    row.iter().zip(c).map(|(r, c)| r * c).sum()
}

/// Builds a guess of `kind` for a leg; CI and CR plan the CBC path first (or use `cbc`).
pub fn build(
    kind: GuessKind,
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    ac: &Aircraft,
    cbc: Option<&PlannedPath>,
) -> Result<TimedGuess, crate::cbc::NoPath> {
    Ok(match kind {
        GuessKind::Si => straight(from, to, ac),
        GuessKind::Bi => bspline(from, to, obstacles, ac),
        GuessKind::Vi => vertical_section(from, to, obstacles, ac),
        GuessKind::Ci | GuessKind::Cr => {
            let owned;
            let p = match cbc {
                Some(p) => p,
                None => {
                    owned = plan(from, to, obstacles, ac)?;
                    &owned
                }
            };
            if kind == GuessKind::Ci {
                cbc_fitted(p, from, to, ac)
            } else {
                cbc_resampled(p, from, to, ac)
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chebyshev_fit_reproduces_polynomials() {
        let x: Vec<f64> = (0..50).map(|i| -1.0 + 2.0 * i as f64 / 49.0).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|x| 3.0 - 2.0 * x + 0.5 * x.powi(4) - x.powi(5))
            .collect();
        let c = chebyshev_fit(&x, &y, 7);
        for (xi, yi) in x.iter().zip(&y) {
            assert!((chebyshev_eval(&c, *xi) - yi).abs() < 1e-9);
        }
    }
}
