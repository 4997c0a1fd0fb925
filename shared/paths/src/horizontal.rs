//! The horizontal projection of a path as a chain of pieces: circular arcs of the turn
//! radius, straight lines and B-spline segments, sampled by horizontal arc length.

use crate::bspline::Spline2;
use crate::dubins::DubinsPath;
use crate::geom::{Pose2, Turn, advance, course_of, dist};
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
                Pose2::new(p[0], p[1], course_of(d1))
            }
        }
    }

    /// A lower bound on the horizontal distance from `c` to any point of the piece.
    pub fn distance_lower_bound(&self, c: [f64; 2]) -> f64 {
        match self {
            Piece::Line { start, length } => {
                let h = start.heading();
                let t = ((c[0] - start.x) * h[0] + (c[1] - start.y) * h[1]).clamp(0.0, *length);
                dist(c, [start.x + t * h[0], start.y + t * h[1]])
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
                let ang = |p: [f64; 2]| (p[1] - centre[1]).atan2(p[0] - centre[0]);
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
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in &sp.control {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                let dx = (lo[0] - c[0]).max(c[0] - hi[0]).max(0.0);
                let dy = (lo[1] - c[1]).max(c[1] - hi[1]).max(0.0);
                dx.hypot(dy)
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
