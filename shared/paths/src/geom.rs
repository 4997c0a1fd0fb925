//! Plane geometry in the compass convention of docs/specification.md: course ψ = 0 points to +y and grows
//! clockwise, so the unit heading is (sin ψ, cos ψ) and a right turn makes ψ grow.

use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

/// A horizontal pose: position (m) and compass course (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub course: f64,
}

impl Pose2 {
    pub fn new(x: f64, y: f64, course: f64) -> Self {
        Pose2 { x, y, course }
    }

    /// The pose at point `p` with course `course`.
    #[inline]
    pub fn at(p: Point2<f64>, course: f64) -> Self {
        Pose2::new(p.x, p.y, course)
    }

    #[inline]
    pub fn heading(&self) -> Vector2<f64> {
        heading(self.course)
    }

    #[inline]
    pub fn point(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }
}

/// Unit vector of a compass course.
#[inline]
pub fn heading(course: f64) -> Vector2<f64> {
    let (s, c) = course.sin_cos();
    Vector2::new(s, c)
}

/// Compass course of a direction vector.
#[inline]
pub fn course_of(d: Vector2<f64>) -> f64 {
    d.x.atan2(d.y)
}

/// Angle wrapped to [0, 2π).
#[inline]
pub fn wrap_tau(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r >= TAU { 0.0 } else { r }
}

/// Angle wrapped to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let r = wrap_tau(a);
    if r > std::f64::consts::PI { r - TAU } else { r }
}

/// Euclidean distance between two points.
#[inline]
pub fn dist(a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a - b).norm()
}

/// Turn direction: `Left` makes the course decrease (counter-clockwise seen from above).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Turn {
    Left,
    Right,
}

impl Turn {
    /// +1 for right (ψ grows), −1 for left.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Turn::Left => -1.0,
            Turn::Right => 1.0,
        }
    }

    pub fn letter(self) -> char {
        match self {
            Turn::Left => 'L',
            Turn::Right => 'R',
        }
    }

    /// Centre of the turning circle of radius `r` tangent to `pose`.
    #[inline]
    pub fn centre(self, pose: &Pose2, r: f64) -> Point2<f64> {
        let (s, c) = pose.course.sin_cos();
        // (cos ψ, −sin ψ) is the heading turned a quarter to the right.
        pose.point() + Vector2::new(c, -s) * (self.sign() * r)
    }
}

/// The pose reached after flying arc length `s` on a turn of radius `r` (or straight when
/// `turn` is `None`) from `pose`.
#[inline]
pub fn advance(pose: &Pose2, turn: Option<Turn>, r: f64, s: f64) -> Pose2 {
    match turn {
        None => Pose2::at(pose.point() + pose.heading() * s, pose.course),
        Some(t) => {
            let sg = t.sign();
            let psi = pose.course + sg * s / r;
            let (sn, cs) = psi.sin_cos();
            Pose2::at(t.centre(pose, r) - Vector2::new(cs, -sn) * (sg * r), psi)
        }
    }
}
