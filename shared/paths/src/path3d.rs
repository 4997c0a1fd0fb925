//! A 3D path = a horizontal path plus a vertical profile over its arc length (docs/specification.md
//! stage 1). Where the altitude change is too steep for the horizontal length, whole
//! circles are added to an end arc (helix turns) instead of failing.

use crate::geom::dist;
use crate::horizontal::{HorizontalPath, Piece};
use crate::vertical::{VerticalError, VerticalProfile};
use nalgebra::Point2;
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

    /// Radius of the first arc (the one that carries any helix turns); 0 without arcs.
    pub fn horizontal_radius(&self) -> f64 {
        match self.horizontal.pieces.first() {
            Some(Piece::Arc { radius, .. }) => *radius,
            _ => 0.0,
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
    /// skipped; the others are sampled (coarsely, then finely where the coarse bound is
    /// negative) and half the 3D sample spacing is subtracted.
    pub fn min_clearance(&self, obstacles: &[Obstacle]) -> f64 {
        let mut worst = f64::INFINITY;
        let mut s0 = 0.0;
        let mut near: Vec<&Obstacle> = Vec::new();
        for piece in &self.horizontal.pieces {
            near.clear();
            for o in obstacles {
                let lb = piece.distance_lower_bound(Point2::new(o.x_m, o.y_m));
                if lb >= o.radius_m {
                    worst = worst.min(lb - o.radius_m);
                } else {
                    near.push(o);
                }
            }
            if !near.is_empty() {
                let mut c = self.piece_clearance(piece, s0, &near, 50.0);
                if c < 0.0 {
                    c = self.piece_clearance(piece, s0, &near, 5.0);
                }
                worst = worst.min(c);
            }
            s0 += piece.length();
        }
        worst
    }

    /// Certified clearance lower bound of one piece (starting at horizontal arc length `s0`)
    /// against `near` obstacles, sampled every `step_h_m` horizontally.
    fn piece_clearance(&self, piece: &Piece, s0: f64, near: &[&Obstacle], step_h_m: f64) -> f64 {
        let slope = 1.0 / self.max_abs_pitch().cos();
        let mut worst = f64::INFINITY;
        let mut check = |xy: Point2<f64>, s_local: &dyn Fn() -> f64, step_h: f64| {
            let margin = 0.5 * step_h * slope;
            let mut h: Option<f64> = None;
            for o in near {
                let dh = dist(xy, Point2::new(o.x_m, o.y_m));
                // The horizontal distance alone bounds the 3D one; the altitude (which needs
                // the arc length, costly on a spline) only where that is not enough.
                if dh - margin >= o.radius_m {
                    worst = worst.min(dh - o.radius_m - margin);
                    continue;
                }
                let hh = *h.get_or_insert_with(|| self.vertical.at(s0 + s_local()).0);
                worst = worst.min(o.clearance([xy.x, xy.y, hh]) - margin);
            }
        };
        match piece {
            // A spline is stepped in its parameter, the step bounded by its speed.
            Piece::Spline(sp) => {
                let vmax = sp.max_speed_bound();
                let n = ((vmax * sp.basis.domain() / step_h_m).ceil() as usize).max(1);
                let du = sp.basis.domain() / n as f64;
                for k in 0..=n {
                    let u = k as f64 * du;
                    check(sp.eval(u).0, &|| sp.s_at(u), vmax * du);
                }
            }
            // A line only where it passes within a radius of some obstacle.
            Piece::Line { start, length } => {
                let h = start.heading();
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for o in near {
                    let rel = Point2::new(o.x_m, o.y_m) - start.point();
                    let along = rel.dot(&h);
                    let lat2 = rel.norm_squared() - along * along;
                    let r = o.radius_m + step_h_m;
                    if lat2 < r * r {
                        let half = (r * r - lat2).sqrt();
                        lo = lo.min(along - half);
                        hi = hi.max(along + half);
                    }
                }
                let (lo, hi) = (lo.max(0.0), hi.min(*length));
                if hi >= lo {
                    let n = (((hi - lo) / step_h_m).ceil() as usize).max(1);
                    let step = (hi - lo) / n as f64;
                    for k in 0..=n {
                        let s = lo + k as f64 * step;
                        check(start.point() + h * s, &|| s, step);
                    }
                }
            }
            Piece::Arc { .. } => {
                let len = piece.length();
                let n = ((len / step_h_m).ceil() as usize).max(1);
                let step = len / n as f64;
                for k in 0..=n {
                    let pose = piece.pose_at(k as f64 * step);
                    check(pose.point(), &|| k as f64 * step, step);
                }
            }
        }
        worst
    }
}
