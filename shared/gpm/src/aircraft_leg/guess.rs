//! A leg's first guess: the straight line of docs/prototype-notes.md (SI), and the end
//! course unwrapped either way round.

use super::*;

/// A first guess for a leg: states (and optionally controls) sampled along a path, time
/// from 0; its last time is the estimated duration. Without controls, α̇ and μ̇ come from
/// differences of α and μ and the throttle is 0.5.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialGuess {
    pub t_s: Vec<f64>,
    pub states: Vec<[f64; 8]>,
    pub controls: Option<Vec<[f64; 3]>>,
}

impl InitialGuess {
    pub fn duration_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1] - self.t_s[0]
    }
    pub(crate) fn to_guess(&self) -> Guess {
        let n = self.t_s.len();
        let u = match &self.controls {
            Some(c) => c.iter().map(|c| c.to_vec()).collect(),
            None => (0..n)
                .map(|i| {
                    let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                    let dt = (self.t_s[b] - self.t_s[a]).max(1e-9);
                    let d = |k: usize| (self.states[b][k] - self.states[a][k]) / dt;
                    vec![d(ALPHA), d(MU), 0.5]
                })
                .collect(),
        };
        Guess {
            t: self.t_s.clone(),
            x: self.states.iter().map(|s| s.to_vec()).collect(),
            u: Some(u),
        }
    }
}

/// The end course unwrapped to lie within π of `reference` (a course near the leg's end).
pub fn unwrap_course_near(course: f64, reference: f64) -> f64 {
    course + TAU * ((reference - course) / TAU).round()
}

/// The two candidate end courses: the shortest turn from the start course, and the other
/// way round.
pub fn end_course_candidates(start: &StateRad, end: &StateRad) -> (f64, f64) {
    let short = unwrap_course_near(end.course, start.course);
    let other = if short >= start.course {
        short - TAU
    } else {
        short + TAU
    };
    (short, other)
}

/// docs/prototype-notes.md's SI: the straight line, course interpolated from the start course to
/// `end_course` (already unwrapped), V = 250, γ = 0, α = 0.05, δ = 0.5, t_f = distance/250.
pub fn straight_line_guess(start: &StateRad, end: &StateRad, end_course: f64) -> InitialGuess {
    let dist =
        ((end.x - start.x).powi(2) + (end.y - start.y).powi(2) + (end.h - start.h).powi(2)).sqrt();
    let tf = (dist / 250.0).max(1.0);
    let k = 50;
    let mut t_s = Vec::with_capacity(k + 1);
    let mut states = Vec::with_capacity(k + 1);
    for i in 0..=k {
        let s = i as f64 / k as f64;
        let l = |a: f64, b: f64| a + s * (b - a);
        t_s.push(s * tf);
        states.push([
            l(start.x, end.x),
            l(start.y, end.y),
            l(start.h, end.h),
            250.0,
            0.0,
            l(start.course, end_course),
            0.05,
            0.0,
        ]);
    }
    InitialGuess {
        t_s,
        states,
        controls: Some(vec![[0.0, 0.0, 0.5]; k + 1]),
    }
}

/// A guess from a solution: its ≤ 1-s resampling.
pub(super) fn own_guess(sol: &GpmSolution) -> Guess {
    let r = sol.resample(1.0);
    Guess {
        t: r.t,
        x: r.x,
        u: Some(r.u),
    }
}
