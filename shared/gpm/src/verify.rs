//! Dormand–Prince 5(4) with step-size control (Hairer, Nørsett & Wanner, Solving ODEs I,
//! §II.4–5), and a generic problem's integration over its solution's control polynomials
//! (the known-answer tests; a leg is checked as flown, src/flown.rs).

use crate::problem::OcpProblem;
use crate::solution::{GpmSolution, Trajectory};

/// Tolerances of the reference integration.
#[derive(Debug, Clone, Copy)]
pub struct IntegrationSettings {
    pub rtol: f64,
    pub atol: f64,
    /// Longest step; also the spacing bound of the recorded grid.
    pub max_step: f64,
}

impl Default for IntegrationSettings {
    fn default() -> Self {
        IntegrationSettings {
            rtol: 1e-10,
            atol: 1e-9,
            max_step: 0.5,
        }
    }
}

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (= last row of A, FSAL) and the fourth-order embedded ones.
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// Integrates ẋ = rhs(t, x) from t0 to t1 (`rhs(t, x, ẋ)` writes ẋ), recording the time
/// and state after every accepted step in `out` when one is given (t0 itself is not
/// recorded). `step`: the first step to try (≤ 0: 1 % of the span, at most the span and
/// `max_step`); on return, the step proposed for after t1 — when the last step was cut short
/// to end on t1, the larger of the step proposed before it and the one its error estimate
/// gives — so that a run of short spans (the pieces of a control history) need not start
/// small each time.
pub fn dopri5<F: FnMut(f64, &[f64], &mut [f64])>(
    mut rhs: F,
    t0: f64,
    t1: f64,
    x0: &[f64],
    s: &IntegrationSettings,
    mut out: Option<&mut Trajectory>,
    step: &mut f64,
) -> Vec<f64> {
    let n = x0.len();
    let mut t = t0;
    let mut x = x0.to_vec();
    let mut h = if *step > 0.0 {
        step.min(s.max_step)
    } else {
        (t1 - t0)
            .min(s.max_step)
            .min(0.01 * (t1 - t0).abs().max(1e-3))
    };
    // The seven stages' derivatives, stage j at k[j n .. (j + 1) n].
    let mut k = vec![0.0; 7 * n];
    let mut xs = vec![0.0; n];
    let mut xn = vec![0.0; n];
    rhs(t, &x, &mut k[..n]);
    let mut steps = 0usize;
    while t < t1 && steps < 1_000_000 {
        steps += 1;
        // The last step ends on t1; the step proposed for after it stays as it was.
        let ht = h.min(t1 - t);
        for st in 1..7 {
            for i in 0..n {
                let mut acc = 0.0;
                for j in 0..st {
                    acc += A[st][j] * k[j * n + i];
                }
                xs[i] = x[i] + ht * acc;
            }
            let (_, stage) = k.split_at_mut(st * n);
            rhs(t + C[st] * ht, &xs, &mut stage[..n]);
        }
        let mut err: f64 = 0.0;
        for i in 0..n {
            let (mut acc5, mut acc_e) = (0.0, 0.0);
            for j in 0..7 {
                acc5 += B5[j] * k[j * n + i];
                acc_e += (B5[j] - B4[j]) * k[j * n + i];
            }
            xn[i] = x[i] + ht * acc5;
            let sc = s.atol + s.rtol * x[i].abs().max(xn[i].abs());
            err = err.max((ht * acc_e / sc).abs());
        }
        let accepted = err <= 1.0 || ht < 1e-12;
        if accepted {
            t += ht;
            std::mem::swap(&mut x, &mut xn);
            k.copy_within(6 * n..7 * n, 0);
            if let Some(out) = out.as_deref_mut() {
                out.t.push(t);
                out.x.push(x.clone());
                out.u.push(vec![]);
            }
        }
        let fac = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h = if accepted && ht < h {
            h.max(ht * fac)
        } else {
            ht * fac
        }
        .min(s.max_step);
    }
    *step = h;
    x
}

/// Integrates the problem's dynamics over the solution's controls (Lagrange interpolation
/// through the LG-node controls of each interval), restarting at interval boundaries where the control polynomial changes.
/// Returns the recorded trajectory, controls filled in at each recorded time.
pub fn integrate<P: OcpProblem>(p: &P, sol: &GpmSolution, s: &IntegrationSettings) -> Trajectory {
    let mut x = sol.intervals[0].x[0].clone();
    let mut out = Trajectory {
        t: vec![0.0],
        x: vec![x.clone()],
        u: vec![vec![]],
    };
    let mut step = 0.0;
    for iv in &sol.intervals {
        let ctrl = |t: f64| -> Vec<f64> { iv.control_at(t) };
        x = dopri5(
            |t, xs, dx| p.dynamics(xs, &ctrl(t), dx),
            iv.t0,
            iv.t1,
            &x,
            s,
            Some(&mut out),
            &mut step,
        );
    }
    let last_iv = sol.intervals.len() - 1;
    for (i, t) in out.t.iter().enumerate() {
        let j = sol.interval_index(*t).min(last_iv);
        out.u[i] = sol.intervals[j].control_at(*t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dopri5_exponential_and_oscillator() {
        let s = IntegrationSettings::default();
        let mut tr = Trajectory {
            t: vec![],
            x: vec![],
            u: vec![],
        };
        let x = dopri5(
            |_, x, dx| dx[0] = x[0],
            0.0,
            1.0,
            &[1.0],
            &s,
            Some(&mut tr),
            &mut 0.0,
        );
        assert!((x[0] - std::f64::consts::E).abs() < 1e-8);
        let x = dopri5(
            |_, x, dx| {
                dx[0] = x[1];
                dx[1] = -x[0];
            },
            0.0,
            10.0,
            &[1.0, 0.0],
            &s,
            Some(&mut tr),
            &mut 0.0,
        );
        assert!((x[0] - 10f64.cos()).abs() < 1e-8 && (x[1] + 10f64.sin()).abs() < 1e-8);
    }

    /// Spans integrated one after the other with the step carried: as accurate as one
    /// span, and a sliver of a span (a step cut short to end on it) does not shrink the
    /// step the next span starts with.
    #[test]
    fn the_step_carried_across_spans() {
        let s = IntegrationSettings::default();
        let grow = |_: f64, x: &[f64], dx: &mut [f64]| dx[0] = x[0];
        let (mut x, mut step) = (vec![1.0], 0.0);
        for i in 0..100 {
            let (a, b) = (i as f64 / 100.0, (i + 1) as f64 / 100.0);
            x = dopri5(grow, a, b, &x, &s, None, &mut step);
        }
        assert!((x[0] - std::f64::consts::E).abs() < 1e-8, "{}", x[0]);
        let mut step = 0.0;
        let x = dopri5(grow, 0.0, 1.0, &[1.0], &s, None, &mut step);
        let before = step;
        let x = dopri5(grow, 1.0, 1.0 + 1e-9, &x, &s, None, &mut step);
        assert!(
            step >= before,
            "step {step} after a sliver, {before} before"
        );
        let x = dopri5(grow, 1.0 + 1e-9, 2.0, &x, &s, None, &mut step);
        assert!((x[0] - 2f64.exp()).abs() < 1e-7, "{}", x[0]);
    }
}
