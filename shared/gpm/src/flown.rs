//! What a user flies (docs/method.md "The flown trajectory"): the control history — piecewise
//! constant, each piece holding the mean of the solution's control polynomial over it, clamped
//! to the bounds, so that it lies within them at every instant and carries the integral of
//! the rates α̇, μ̇ (and so α, μ) exactly — and the states the dynamics give for it,
//! integrated from the initial state.

use crate::lg::lg_nodes_weights;
use crate::problem::Bound;
use crate::solution::{GpmSolution, Trajectory};
use crate::verify::{IntegrationSettings, dopri5};

/// Piecewise-constant controls (zero-order hold): `u[i]` from `t_s[i]` up to `t_s[i + 1]`;
/// `t_s` strictly increasing from 0 to t_f, the last `u` (at t_f) repeats the one before.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlHistory {
    pub t_s: Vec<f64>,
    pub u: Vec<Vec<f64>>,
}

impl ControlHistory {
    /// The history of a solution: pieces at most `dt_max` long, each interval of the mesh
    /// split evenly, each piece the mean of the interval's control polynomial over it (a
    /// 4-point Gauss rule, exact for the degree ≤ 7 polynomials of 8-point intervals and
    /// close beyond), held within `bounds` by [`hold_within`].
    pub fn of_solution(sol: &GpmSolution, bounds: &[Bound], dt_max: f64) -> ControlHistory {
        let (gx, gw) = lg_nodes_weights(4);
        let mut t_s: Vec<f64> = Vec::new();
        let mut u: Vec<Vec<f64>> = Vec::new();
        for iv in &sol.intervals {
            let k = ((iv.t1 - iv.t0) / dt_max).ceil().max(1.0) as usize;
            let h = (iv.t1 - iv.t0) / k as f64;
            for i in 0..k {
                let a = iv.t0 + h * i as f64;
                let mut mean = vec![0.0; bounds.len()];
                for (x, w) in gx.iter().zip(&gw) {
                    let c = iv.control_at(a + 0.5 * h * (x + 1.0));
                    for (m, v) in mean.iter_mut().zip(&c) {
                        *m += 0.5 * w * v;
                    }
                }
                t_s.push(a);
                u.push(mean);
            }
        }
        t_s.push(sol.t_f);
        hold_within(&t_s, &mut u, bounds);
        u.push(u[u.len() - 1].clone());
        ControlHistory { t_s, u }
    }

    /// A history from untrusted parts (a file, a reply over the network): `t_s` from 0 to
    /// `t_f`, strictly increasing, at most `max_pieces` long, with as many rows of
    /// `n_controls` finite numbers. The error names the part: (`"t_s[5]"`, "times must increase").
    pub fn checked(
        t_s: &[f64],
        u: &[Vec<f64>],
        t_f: f64,
        n_controls: usize,
        max_pieces: usize,
    ) -> Result<ControlHistory, (String, String)> {
        let bad = |p: String, m: String| Err((p, m));
        if !(t_f.is_finite() && t_f > 0.0) {
            return bad("t_f".into(), format!("{t_f} is not a positive duration"));
        }
        if t_s.len() < 2 || t_s.len() != u.len() || t_s.len() > max_pieces {
            return bad(
                "t_s".into(),
                format!(
                    "{} times and {} controls: needs 2 to {max_pieces} of each, as many of one as of the other",
                    t_s.len(),
                    u.len()
                ),
            );
        }
        if t_s[0] != 0.0 || (t_s[t_s.len() - 1] - t_f).abs() > 1e-6 * t_f.max(1.0) {
            return bad("t_s".into(), format!("must run from 0 to t_f = {t_f} s"));
        }
        if let Some(i) = t_s.windows(2).position(|w| !(w[1] > w[0])) {
            return bad(format!("t_s[{}]", i + 1), "times must increase".into());
        }
        if let Some(i) = u
            .iter()
            .position(|c| c.len() != n_controls || c.iter().any(|v| !v.is_finite()))
        {
            return bad(
                format!("control[{i}]"),
                format!("must be {n_controls} finite numbers"),
            );
        }
        Ok(ControlHistory {
            t_s: t_s.to_vec(),
            u: u.to_vec(),
        })
    }

    pub fn duration_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }

    /// Index i of the piece [t_s[i], t_s[i+1]) that holds t (clamped to the ends).
    fn piece(&self, t: f64) -> usize {
        let last = self.t_s.len() - 2;
        match self.t_s.binary_search_by(|p| p.total_cmp(&t)) {
            Ok(i) => i.min(last),
            Err(i) => i.saturating_sub(1).min(last),
        }
    }

    /// The controls at time t (the first piece's before 0, the last one's from t_f on).
    pub fn at(&self, t: f64) -> &[f64] {
        &self.u[self.piece(t)]
    }
}

/// Clamps each piece to its bounds and carries what was cut (value × duration) on to the
/// following pieces that have room, so that the integral of every control — for α̇ and μ̇,
/// the angles α and μ themselves — is kept where the polynomials overshoot slightly between
/// the points where the solve bounded them. What cannot be placed before t_f is dropped.
fn hold_within(t_s: &[f64], u: &mut [Vec<f64>], bounds: &[Bound]) {
    for (c, b) in bounds.iter().enumerate() {
        let mut carry = 0.0;
        for (i, piece) in u.iter_mut().enumerate() {
            let h = t_s[i + 1] - t_s[i];
            let want = piece[c] + carry / h;
            piece[c] = b.clamp(want);
            carry = (want - piece[c]) * h;
        }
    }
}

/// Uniform times from 0 to `t_f`, at most `dt_max` apart, the last exactly `t_f`.
pub fn uniform_grid(t_f: f64, dt_max: f64) -> Vec<f64> {
    let k = (t_f / dt_max).ceil().max(1.0) as usize;
    (0..=k)
        .map(|i| {
            if i == k {
                t_f
            } else {
                t_f * i as f64 / k as f64
            }
        })
        .collect()
}

/// Integrates ẋ = rhs(x, u(t)) from `x0` over the history (`rhs(x, u, ẋ)` writes ẋ),
/// recording the state at every time of `grid` (increasing, from 0 to t_f). The integrator
/// restarts at every breakpoint of the history, where the controls jump, so each step sees
/// constant controls; the step size is carried over from piece to piece.
pub fn fly<F: FnMut(&[f64], &[f64], &mut [f64])>(
    mut rhs: F,
    history: &ControlHistory,
    x0: &[f64],
    grid: &[f64],
    s: &IntegrationSettings,
) -> Trajectory {
    let mut stops: Vec<f64> = history.t_s.iter().chain(grid).cloned().collect();
    stops.sort_by(f64::total_cmp);
    stops.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs().max(1.0));
    let mut out = Trajectory {
        t: Vec::with_capacity(grid.len()),
        x: Vec::with_capacity(grid.len()),
        u: Vec::with_capacity(grid.len()),
    };
    let mut x = x0.to_vec();
    let mut g = 0;
    // Carried from piece to piece: the state derivatives jump only by the controls' share,
    // so the last step size stays a good first guess.
    let mut step = 0.0;
    let record = |t: f64, x: &[f64], g: &mut usize, out: &mut Trajectory| {
        while *g < grid.len() && (grid[*g] - t).abs() <= 1e-12 * t.abs().max(1.0) {
            out.t.push(grid[*g]);
            out.x.push(x.to_vec());
            out.u.push(history.at(grid[*g]).to_vec());
            *g += 1;
        }
    };
    record(stops[0], &x, &mut g, &mut out);
    for w in stops.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b > a {
            let u = history.at(0.5 * (a + b));
            x = dopri5(|_, xs, dx| rhs(xs, u, dx), a, b, &x, s, None, &mut step);
        }
        record(b, &x, &mut g, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history() -> ControlHistory {
        ControlHistory {
            t_s: vec![0.0, 1.0, 3.0],
            u: vec![vec![2.0], vec![-1.0], vec![-1.0]],
        }
    }

    #[test]
    fn held_over_each_piece_and_outside() {
        let h = history();
        assert_eq!(h.at(-1.0), &[2.0]);
        assert_eq!(h.at(0.5), &[2.0]);
        assert_eq!(h.at(1.0), &[-1.0]);
        assert_eq!(h.at(2.9), &[-1.0]);
        assert_eq!(h.at(5.0), &[-1.0]);
    }

    #[test]
    fn flying_steps_integrates_them_exactly() {
        // ẋ = u, ẏ = x: x is piecewise linear and y piecewise quadratic in closed form.
        let h = history();
        let grid = uniform_grid(3.0, 0.25);
        let rhs = |x: &[f64], u: &[f64], dx: &mut [f64]| {
            dx[0] = u[0];
            dx[1] = x[0];
        };
        let tr = fly(rhs, &h, &[0.0, 0.0], &grid, &IntegrationSettings::default());
        assert_eq!(tr.t, grid);
        for (t, x) in tr.t.iter().zip(&tr.x) {
            let (xe, ye) = if *t <= 1.0 {
                (2.0 * t, t * t)
            } else {
                let s = t - 1.0;
                (2.0 - s, 1.0 + 2.0 * s - 0.5 * s * s)
            };
            assert!(
                (x[0] - xe).abs() < 1e-9 && (x[1] - ye).abs() < 1e-9,
                "t {t}: {x:?}"
            );
        }
    }
}
