//! Shortest paths of bounded curvature in the plane (Dubins 1957): all six words
//! LSL, LSR, RSL, RSR, RLR, LRL in closed form, the shortest kept. The closed forms are
//! derived in the mathematical frame (angles counter-clockwise from +x) and converted at
//! the boundary; see docs/paths.md.

use crate::geom::{Pose2, Turn, advance};
use std::f64::consts::{FRAC_PI_2, TAU};

/// The six Dubins words.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Word {
    Lsl,
    Lsr,
    Rsl,
    Rsr,
    Rlr,
    Lrl,
}

pub const ALL_WORDS: [Word; 6] = [
    Word::Lsl,
    Word::Lsr,
    Word::Rsl,
    Word::Rsr,
    Word::Rlr,
    Word::Lrl,
];

impl Word {
    /// The three segments: `Some(turn)` for an arc, `None` for the straight middle.
    pub fn segments(self) -> [Option<Turn>; 3] {
        use Turn::{Left as L, Right as R};
        match self {
            Word::Lsl => [Some(L), None, Some(L)],
            Word::Lsr => [Some(L), None, Some(R)],
            Word::Rsl => [Some(R), None, Some(L)],
            Word::Rsr => [Some(R), None, Some(R)],
            Word::Rlr => [Some(R), Some(L), Some(R)],
            Word::Lrl => [Some(L), Some(R), Some(L)],
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Word::Lsl => "LSL",
            Word::Lsr => "LSR",
            Word::Rsl => "RSL",
            Word::Rsr => "RSR",
            Word::Rlr => "RLR",
            Word::Lrl => "LRL",
        }
    }

    /// The CSC word with the given first and last turns.
    pub fn csc(first: Turn, last: Turn) -> Word {
        match (first, last) {
            (Turn::Left, Turn::Left) => Word::Lsl,
            (Turn::Left, Turn::Right) => Word::Lsr,
            (Turn::Right, Turn::Left) => Word::Rsl,
            (Turn::Right, Turn::Right) => Word::Rsr,
        }
    }
}

/// One Dubins path: a start pose, the radius, a word and its three segment lengths (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    pub start: Pose2,
    pub radius: f64,
    pub word: Word,
    pub lengths: [f64; 3],
}

impl DubinsPath {
    pub fn length(&self) -> f64 {
        self.lengths[0] + self.lengths[1] + self.lengths[2]
    }

    /// The pose after arc length `s` (clamped to the path).
    pub fn pose_at(&self, s: f64) -> Pose2 {
        let mut s = s.clamp(0.0, self.length());
        let mut pose = self.start;
        for (seg, &len) in self.word.segments().iter().zip(&self.lengths) {
            if s <= len {
                return advance(&pose, *seg, self.radius, s);
            }
            pose = advance(&pose, *seg, self.radius, len);
            s -= len;
        }
        pose
    }

    /// Pose at the end of segment `i` (0, 1 or 2).
    pub fn segment_end(&self, i: usize) -> Pose2 {
        let s: f64 = self.lengths[..=i].iter().sum();
        self.pose_at(s)
    }
}

/// Squared normalised straight length below which the two circles of LSL/RSR coincide.
const COINCIDENT: f64 = 1e-12;

#[inline]
fn m2pi(a: f64) -> f64 {
    a.rem_euclid(TAU)
}

/// Precomputed quantities of the normalised problem shared by all six words.
struct Normalised {
    d: f64,
    alpha: f64,
    beta: f64,
    sa: f64,
    ca: f64,
    sb: f64,
    cb: f64,
    cab: f64,
}

impl Normalised {
    fn new(from: &Pose2, to: &Pose2, r: f64) -> Self {
        let v = to.point() - from.point();
        let d = v.norm() / r;
        let phi = if d > 0.0 { v.y.atan2(v.x) } else { 0.0 };
        // Mathematical headings θ = π/2 − ψ.
        let alpha = m2pi(FRAC_PI_2 - from.course - phi);
        let beta = m2pi(FRAC_PI_2 - to.course - phi);
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        Normalised {
            d,
            alpha,
            beta,
            sa,
            ca,
            sb,
            cb,
            cab: (alpha - beta).cos(),
        }
    }

    /// Normalised segment lengths (t, p, q) of `word`, or `None` where it does not exist.
    fn word(&self, word: Word) -> Option<[f64; 3]> {
        let Normalised {
            d,
            alpha: a,
            beta: b,
            sa,
            ca,
            sb,
            cb,
            cab,
        } = *self;
        match word {
            Word::Lsl => {
                let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb);
                if p2 < 0.0 {
                    return None;
                }
                // Coincident circles (p = 0) leave the tangent direction undefined: one arc.
                let th = if p2 < COINCIDENT {
                    b
                } else {
                    (cb - ca).atan2(d + sa - sb)
                };
                Some([m2pi(th - a), p2.sqrt(), m2pi(b - th)])
            }
            Word::Rsr => {
                let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa);
                if p2 < 0.0 {
                    return None;
                }
                let th = if p2 < COINCIDENT {
                    b
                } else {
                    (ca - cb).atan2(d - sa + sb)
                };
                Some([m2pi(a - th), p2.sqrt(), m2pi(th - b)])
            }
            Word::Lsr => {
                let p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                let th = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
                Some([m2pi(th - a), p, m2pi(th - b)])
            }
            Word::Rsl => {
                let p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                let th = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
                Some([m2pi(a - th), p, m2pi(b - th)])
            }
            Word::Rlr => {
                let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
                if c.abs() > 1.0 {
                    return None;
                }
                let p = m2pi(TAU - c.acos());
                let t = m2pi(a - (ca - cb).atan2(d - sa + sb) + 0.5 * p);
                Some([t, p, m2pi(a - b - t + p)])
            }
            Word::Lrl => {
                let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0;
                if c.abs() > 1.0 {
                    return None;
                }
                let p = m2pi(TAU - c.acos());
                let t = m2pi(-a - (ca - cb).atan2(d + sa - sb) + 0.5 * p);
                Some([t, p, m2pi(b - a - t + p)])
            }
        }
    }
}

/// The path of one word from `from` to `to` with turn radius `r`, if that word exists.
pub fn word_path(from: &Pose2, to: &Pose2, r: f64, word: Word) -> Option<DubinsPath> {
    let n = Normalised::new(from, to, r);
    n.word(word).map(|l| DubinsPath {
        start: *from,
        radius: r,
        word,
        lengths: [l[0] * r, l[1] * r, l[2] * r],
    })
}

/// Every existing word's path, in the order of [`ALL_WORDS`].
pub fn all_paths(from: &Pose2, to: &Pose2, r: f64) -> Vec<DubinsPath> {
    let n = Normalised::new(from, to, r);
    ALL_WORDS
        .iter()
        .filter_map(|&w| {
            n.word(w).map(|l| DubinsPath {
                start: *from,
                radius: r,
                word: w,
                lengths: [l[0] * r, l[1] * r, l[2] * r],
            })
        })
        .collect()
}

/// The shortest Dubins path from `from` to `to` with minimum turn radius `r`.
pub fn shortest(from: &Pose2, to: &Pose2, r: f64) -> DubinsPath {
    let n = Normalised::new(from, to, r);
    let mut best: Option<(f64, Word, [f64; 3])> = None;
    for w in ALL_WORDS {
        if let Some(l) = n.word(w) {
            let len = l[0] + l[1] + l[2];
            if best.is_none_or(|(b, _, _)| len < b) {
                best = Some((len, w, l));
            }
        }
    }
    // LSL and RSR exist for every pair of poses, so `best` is always set.
    let (_, word, l) = best.expect("LSL always exists");
    DubinsPath {
        start: *from,
        radius: r,
        word,
        lengths: [l[0] * r, l[1] * r, l[2] * r],
    }
}
