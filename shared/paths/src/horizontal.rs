//! The horizontal projection of a path as a chain of pieces: circular arcs of the turn
//! radius, straight lines and B-spline segments, sampled by horizontal arc length.

use crate::bspline::Spline2;
use crate::dubins::DubinsPath;
use crate::geom::{Pose2, Turn, advance, course_of, dist};
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq)]
pub enum Piece {
    Arc {
        start: Pose2,
        turn: Turn,
        radius: f64,
        length: f64,
    },
    Line {
        start: Pose2,
        length: f64,
    },
    Spline(Arc<Spline2>),
}

impl Piece {
    pub fn length(&self) -> f64 {
        match self {
            Piece::Arc { length, .. } | Piece::Line { length, .. } => *length,
            Piece::Spline(s) => s.length(),
        }
    }

    pub fn pose_at(&self, s: f64) -> Pose2 {
        match self {
            Piece::Arc {
                start,
                turn,
                radius,
                ..
            } => advance(start, Some(*turn), *radius, s),
            Piece::Line { start, .. } => advance(start, None, 0.0, s),
            Piece::Spline(sp) => {
                let (p, d1, _) = sp.eval(sp.u_at(s));
                Pose2::at(p, course_of(d1))
            }
        }
    }

    /// A lower bound on the horizontal distance from `c` to any point of the piece.
    pub fn distance_lower_bound(&self, c: Point2<f64>) -> f64 {
        match self {
            Piece::Line { start, length } => {
                let h = start.heading();
                let t = (c - start.point()).dot(&h).clamp(0.0, *length);
                dist(c, start.point() + h * t)
            }
            Piece::Arc {
                start,
                turn,
                radius,
                length,
            } => {
                let centre = turn.centre(start, *radius);
                let dc = dist(c, centre);
                if *length >= TAU * radius {
                    return (dc - radius).abs();
                }
                // Angle of c seen from the centre, compared with the swept angles.
                let end = advance(start, Some(*turn), *radius, *length);
                let ang = |p: Point2<f64>| {
                    let v = p - centre;
                    v.y.atan2(v.x)
                };
                let a0 = ang(start.point());
                let sweep = -turn.sign() * length / radius; // mathematical (ccw) sweep
                let ac = ang(c);
                let rel = if sweep >= 0.0 {
                    (ac - a0).rem_euclid(TAU)
                } else {
                    (a0 - ac).rem_euclid(TAU)
                };
                if rel <= sweep.abs() {
                    (dc - radius).abs()
                } else {
                    dist(c, start.point()).min(dist(c, end.point()))
                }
            }
            Piece::Spline(sp) => {
                // The curve lies in the convex hull of its control points, inside their box.
                let (mut lo, mut hi) = (
                    Point2::from([f64::INFINITY; 2]),
                    Point2::from([f64::NEG_INFINITY; 2]),
                );
                for p in &sp.control {
                    lo = lo.inf(p);
                    hi = hi.sup(p);
                }
                // Per axis, how far c lies outside [lo, hi].
                let gap = (lo - c).sup(&(c - hi)).sup(&Vector2::zeros());
                gap.norm()
            }
        }
    }
}

/// A horizontal path: pieces joined end to end with continuous course.
#[derive(Debug, Clone, PartialEq)]
pub struct HorizontalPath {
    pub pieces: Vec<Piece>,
}

impl HorizontalPath {
    pub fn from_dubins(p: &DubinsPath) -> Self {
        let mut pieces = Vec::with_capacity(3);
        let mut pose = p.start;
        for (seg, &len) in p.word.segments().iter().zip(&p.lengths) {
            pieces.push(match seg {
                Some(t) => Piece::Arc {
                    start: pose,
                    turn: *t,
                    radius: p.radius,
                    length: len,
                },
                None => Piece::Line {
                    start: pose,
                    length: len,
                },
            });
            pose = advance(&pose, *seg, p.radius, len);
        }
        HorizontalPath { pieces }
    }

    pub fn length(&self) -> f64 {
        self.pieces.iter().map(Piece::length).sum()
    }

    pub fn pose_at(&self, s: f64) -> Pose2 {
        let mut s = s.max(0.0);
        let last = self.pieces.len() - 1;
        for (k, p) in self.pieces.iter().enumerate() {
            let len = p.length();
            if s <= len || k == last {
                return p.pose_at(s.min(len));
            }
            s -= len;
        }
        unreachable!("a path has at least one piece")
    }

    /// Adds `k` full circles to the first (`at_start`) or last arc piece: the same poses,
    /// a longer horizontal path (Dubins-airplane helix turns for steep altitude changes).
    pub fn with_extra_turns(&self, k: u32, at_start: bool) -> Option<Self> {
        let mut out = self.clone();
        let idx = if at_start { 0 } else { out.pieces.len() - 1 };
        match &mut out.pieces[idx] {
            Piece::Arc { radius, length, .. } => {
                *length += TAU * *radius * k as f64;
                Some(out)
            }
            _ => None,
        }
    }

    /// Turn directions of the first and last arcs, as letters, with the middle letter.
    pub fn word(&self) -> String {
        self.pieces
            .iter()
            .map(|p| match p {
                Piece::Arc { turn, .. } => turn.letter(),
                Piece::Line { .. } => 'S',
                Piece::Spline(_) => 'B',
            })
            .collect()
    }
}
