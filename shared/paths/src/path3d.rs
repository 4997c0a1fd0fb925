//! A 3D path = a horizontal path plus a vertical profile over its arc length (SPEC.md
//! stage 1). Where the altitude change is too steep for the horizontal length, whole
//! circles are added to an end arc (helix turns) instead of failing.

use crate::horizontal::{HorizontalPath, Piece};
use crate::vertical::{VerticalError, VerticalProfile};
use std::f64::consts::TAU;
use uavmp_model::{Obstacle, StateRad};

#[derive(Debug, Clone, PartialEq)]
pub struct Path3 {
    pub horizontal: HorizontalPath,
    pub vertical: VerticalProfile,
    /// Full circles added for altitude (0 almost always).
    pub extra_turns: u32,
}

/// A point of a path: position, compass course and flight-path angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub s_h: f64,
    pub p: [f64; 3],
    pub course: f64,
    pub pitch: f64,
}

impl Path3 {
    /// Lays the vertical profile from `from` to `to` over `horizontal`, adding helix turns
    /// at the start (or else the end) arc when the climb or descent is too steep.
    pub fn build(
        horizontal: HorizontalPath,
        from: &StateRad,
        to: &StateRad,
        r_v: f64,
        gamma_max: f64,
    ) -> Option<Self> {
        let solve =
            |l: f64| VerticalProfile::solve(l, from.h, from.pitch, to.h, to.pitch, r_v, gamma_max);
        match solve(horizontal.length()) {
            Ok(vertical) => Some(Path3 {
                horizontal,
                vertical,
                extra_turns: 0,
            }),
            Err(VerticalError::TooShort { min_length_h_m }) => {
                let r = match horizontal.pieces.first() {
                    Some(Piece::Arc { radius, .. }) => *radius,
                    _ => return None,
                };
                let missing = min_length_h_m - horizontal.length();
                let k = (missing / (TAU * r)).ceil().max(1.0) as u32;
                for k in [k, k + 1] {
                    let h = horizontal.with_extra_turns(k, true)?;
                    if let Ok(vertical) = solve(h.length()) {
                        return Some(Path3 {
                            horizontal: h,
                            vertical,
                            extra_turns: k,
                        });
                    }
                }
                None
            }
        }
    }

    pub fn length_h(&self) -> f64 {
        self.horizontal.length()
    }

    pub fn length_3d(&self) -> f64 {
        self.vertical.length_3d()
    }

    pub fn max_abs_pitch(&self) -> f64 {
        let v = &self.vertical;
        v.gamma0.abs().max(v.gamma_m.abs()).max(v.gamma1.abs())
    }

    pub fn point_at(&self, s_h: f64) -> PathPoint {
        let pose = self.horizontal.pose_at(s_h);
        let (h, pitch) = self.vertical.at(s_h);
        PathPoint {
            s_h,
            p: [pose.x, pose.y, h],
            course: pose.course,
            pitch,
        }
    }

    /// Points at most `max_spacing_3d_m` apart in 3D, both ends included.
    pub fn sample(&self, max_spacing_3d_m: f64) -> Vec<PathPoint> {
        // 3D distance between samples ≤ 3D arc length ≤ Δs_h / cos(max |γ|).
        let ds = max_spacing_3d_m * self.max_abs_pitch().cos() * 0.999;
        let l = self.length_h();
        let n = ((l / ds).ceil() as usize).max(1);
        (0..=n)
            .map(|k| self.point_at(l * k as f64 / n as f64))
            .collect()
    }

    /// The smallest clearance (m) to any obstacle over the continuous path, as a certified
    /// lower bound: pieces whose horizontal distance already exceeds the radius are
    /// skipped; the others are sampled densely and the sample spacing is subtracted.
    pub fn min_clearance(&self, obstacles: &[Obstacle]) -> f64 {
        // A coarse pass certifies most pieces; a fine one settles the close calls.
        let coarse = self.min_clearance_step(obstacles, 50.0);
        if coarse >= 0.0 {
            coarse
        } else {
            self.min_clearance_step(obstacles, 5.0)
        }
    }

    fn min_clearance_step(&self, obstacles: &[Obstacle], step_h_m: f64) -> f64 {
        let slope = 1.0 / self.max_abs_pitch().cos();
        let mut worst = f64::INFINITY;
        let mut s0 = 0.0;
        for piece in &self.horizontal.pieces {
            let len = piece.length();
            for o in obstacles {
                let lb = piece.distance_lower_bound([o.x_m, o.y_m]);
                if lb >= o.radius_m {
                    worst = worst.min(lb - o.radius_m);
                    continue;
                }
                // Sample points with their horizontal arc length; a spline is stepped in
                // its parameter (cheaper than by arc length), the step bounded by its speed.
                let samples: Box<dyn Iterator<Item = ([f64; 2], f64, f64)>> = match piece {
                    Piece::Spline(sp) => {
                        let vmax = sp.max_speed_bound();
                        let n = ((vmax * sp.basis.domain() / step_h_m).ceil() as usize).max(1);
                        let du = sp.basis.domain() / n as f64;
                        Box::new((0..=n).map(move |k| {
                            let u = k as f64 * du;
                            (sp.eval(u).0, sp.s_at(u), vmax * du)
                        }))
                    }
                    _ => {
                        let n = ((len / step_h_m).ceil() as usize).max(1);
                        let step = len / n as f64;
                        Box::new((0..=n).map(move |k| {
                            let pose = piece.pose_at(k as f64 * step);
                            ([pose.x, pose.y], k as f64 * step, step)
                        }))
                    }
                };
                for (xy, s_local, step_h) in samples {
                    let (h, _) = self.vertical.at(s0 + s_local);
                    let c = o.clearance([xy[0], xy[1], h]) - 0.5 * step_h * slope;
                    worst = worst.min(c);
                }
            }
            s0 += len;
        }
        worst
    }
}
