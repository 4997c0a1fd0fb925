//! The CBC planner (docs/specification.md stage 1): the shortest clear path among the six Dubins words
//! and, where they cross a keep-out, the four "C-B-C" paths whose straight middle is
//! replaced by an obstacle-avoiding B-spline. Candidates are taken in order of a lower
//! bound on their length, so most edges solve no SOCP at all and obstacle edges few.

use crate::dubins::{self, Word};
use crate::geom::{Pose2, dist};
use crate::horizontal::{HorizontalPath, Piece};
use crate::path3d::Path3;
use crate::socp_spline::{self, Disc, SplineSettings};
use nalgebra::Point2;
use std::sync::Arc;
use uavmp_model::{Aircraft, Obstacle, StateRad};

/// Extra clearance (m) given to the keep-out discs the spline is planned around.
pub const SPLINE_MARGIN_M: f64 = 30.0;

/// A Dubins path shorter than this (m) is taken as "back to the same pose" and flown as one
/// whole turn.
pub const LOOP_BACK_BELOW_M: f64 = 1.0;

/// A planned edge path.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    pub path: Path3,
    /// "LSR" for a Dubins word, "LBR" for a CBC path with a B-spline middle.
    pub word: String,
    pub avoids_obstacles: bool,
}

impl PlannedPath {
    pub fn length_m(&self) -> f64 {
        self.path.length_3d()
    }
}

/// Why an edge has no path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no feasible path: {reason}")]
pub struct NoPath {
    pub reason: String,
}

fn pose(s: &StateRad) -> Pose2 {
    Pose2::new(s.x, s.y, s.course)
}

/// Plans the shortest feasible path from `from` to `to` for `aircraft` around `obstacles`.
pub fn plan(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
) -> Result<PlannedPath, NoPath> {
    plan_words(from, to, obstacles, aircraft, &|_| true)
}

/// End arcs of more than this (rad) are obtuse: the article's classes, and where the
/// optimum often turns the other way (docs/method.md "Both turn directions").
pub const OBTUSE_ARC_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// The shortest feasible path whose every obtuse end arc of `primary` turns the other way
/// (its first letter, its last, or both flipped); `None` when `primary` has no obtuse end arc
/// or no such path is clear.
pub fn plan_other_turns(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
    primary: &PlannedPath,
) -> Option<PlannedPath> {
    let pieces = &primary.path.horizontal.pieces;
    let obtuse = |p: Option<&Piece>| match p {
        // Whole helix turns do not count (as in the classes of crate::classes).
        Some(Piece::Arc { radius, length, .. }) => {
            (length / radius) % std::f64::consts::TAU > OBTUSE_ARC_RAD
        }
        _ => false,
    };
    let (first, last) = (obtuse(pieces.first()), obtuse(pieces.last()));
    if !first && !last {
        return None;
    }
    let letters: Vec<char> = primary.word.chars().collect();
    let (l0, l2) = (*letters.first()?, *letters.last()?);
    let allowed = move |w: Word| {
        let name: Vec<char> = w.name().chars().collect();
        (!first || name[0] != l0) && (!last || name[2] != l2)
    };
    plan_words(from, to, obstacles, aircraft, &allowed).ok()
}

/// [`plan`] over the Dubins words `allowed` admits.
fn plan_words(
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
    allowed: &dyn Fn(Word) -> bool,
) -> Result<PlannedPath, NoPath> {
    let (p0, p1) = (pose(from), pose(to));
    let r_h = aircraft.r_h_m;
    let build =
        |h: HorizontalPath| Path3::build(h, from, to, aircraft.r_v_m, aircraft.pitch_max_rad);
    // Back to the same point on the same course (a change of speed alone): the words of no
    // length fly one whole turn instead, the loop such a leg needs.
    let loop_back = |h: HorizontalPath| {
        if h.length() < LOOP_BACK_BELOW_M {
            h.with_extra_turns(1, true)
        } else {
            Some(h)
        }
    };
    let mut dubins_paths: Vec<(Word, Path3)> = dubins::all_paths(&p0, &p1, r_h)
        .iter()
        .filter(|d| allowed(d.word))
        .filter_map(|d| {
            loop_back(HorizontalPath::from_dubins(d))
                .and_then(build)
                .map(|p| (d.word, p))
        })
        .collect();
    dubins_paths.sort_by(|a, b| a.1.length_3d().total_cmp(&b.1.length_3d()));
    let mut best: Option<PlannedPath> = None;
    let mut blocked: Vec<(Word, Path3)> = Vec::new();
    for (w, p) in dubins_paths {
        if p.min_clearance(obstacles) >= 0.0 {
            best = Some(PlannedPath {
                path: p,
                word: w.name().to_string(),
                avoids_obstacles: false,
            });
            break;
        }
        blocked.push((w, p));
    }
    // CBC candidates: the blocked CSC words, smallest lower bound on their length first.
    let h_top = from.h.max(to.h)
        + aircraft.r_v_m * (1.0 - from.pitch.abs().max(to.pitch.abs()).cos())
        + 1.0;
    let mut candidates: Vec<(f64, Path3)> = blocked
        .into_iter()
        .filter(|(w, _)| matches!(w, Word::Lsl | Word::Lsr | Word::Rsl | Word::Rsr))
        .map(|(_, p)| (cbc_lower_bound(&p, obstacles, h_top), p))
        .collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut tried = 0;
    for (lower_bound, dubins_3d) in candidates {
        if best.as_ref().is_some_and(|b| b.length_m() <= lower_bound) {
            break;
        }
        tried += 1;
        if let Some(p) = cbc_candidate(&dubins_3d, from, to, obstacles, aircraft)
            && best.as_ref().is_none_or(|b| p.length_m() < b.length_m())
        {
            best = Some(p);
        }
    }
    best.ok_or_else(|| NoPath {
        reason: format!(
            "every Dubins word crosses a keep-out and none of the {tried} C-B-C combinations \
             tried found a clear, curvature-bounded middle segment"
        ),
    })
}

/// A lower bound on the horizontal length of any C-B-C path with the end arcs of the CSC
/// path `p`: the arcs plus, for the middle, the longest of the chord and, for each disc the
/// chord crosses (its keep-out at `h_top`, the smallest radius the path can meet), the
/// shortest way from P1 to P2 through a point of the perpendicular through the disc's
/// centre that lies outside the disc — every clear curve crosses that line there.
fn cbc_lower_bound(p: &Path3, obstacles: &[Obstacle], h_top: f64) -> f64 {
    let pieces = &p.horizontal.pieces;
    let (Some(first), Some(last)) = (pieces.first(), pieces.last()) else {
        return p.length_h();
    };
    let p1 = first.pose_at(first.length());
    let p2 = last.pose_at(0.0);
    let d = dist(p1.point(), p2.point());
    let u = p1.heading();
    let mut middle = d;
    for o in obstacles {
        let r = o.keep_out_radius(h_top);
        let rel = Point2::new(o.x_m, o.y_m) - p1.point();
        let along = rel.dot(&u);
        let lateral = rel.perp(&u).abs();
        if r <= lateral || along <= 0.0 || along >= d {
            continue;
        }
        let y = r - lateral;
        middle = middle.max(along.hypot(y) + (d - along).hypot(y));
    }
    let loops = p.extra_turns as f64 * std::f64::consts::TAU * p.horizontal_radius();
    p.length_h() - loops - d + middle
}

/// One C-B-C path: the end arcs of a blocked CSC path, a B-spline between them.
fn cbc_candidate(
    dubins_3d: &Path3,
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
) -> Option<PlannedPath> {
    let pieces = &dubins_3d.horizontal.pieces;
    let (first, last) = match (&pieces[0], pieces.last()?) {
        (a @ Piece::Arc { .. }, b @ Piece::Arc { .. }) => (a.clone(), b.clone()),
        _ => return None,
    };
    let (
        Piece::Arc {
            start: s1,
            turn: t1,
            radius,
            length: l1,
        },
        Piece::Arc {
            start: s2,
            turn: t2,
            ..
        },
    ) = (&first, &last)
    else {
        return None;
    };
    // Without the helix turns the Dubins 3D path may have added.
    let first = Piece::Arc {
        start: *s1,
        turn: *t1,
        radius: *radius,
        length: l1 - dubins_3d.extra_turns as f64 * std::f64::consts::TAU * radius,
    };
    let p_exit = first.pose_at(first.length());
    let p_entry: Pose2 = *s2;
    // Plan around the keep-out circles at a conservative (low) altitude; retry lower once
    // if the 3D check still finds a conflict.
    let mut h_c = dubins_3d.vertical.min_altitude() - 200.0;
    for _ in 0..2 {
        let discs: Vec<Disc> = obstacles
            .iter()
            .filter_map(|o| {
                let r = o.keep_out_radius(h_c);
                (r > 0.0).then(|| Disc {
                    centre: Point2::new(o.x_m, o.y_m),
                    radius: r + SPLINE_MARGIN_M,
                })
            })
            .collect();
        let middle = avoiding_middle(&p_exit, &p_entry, &discs, aircraft.r_h_m)?;
        let mut pieces = vec![first.clone()];
        pieces.extend(middle);
        pieces.push(last.clone());
        let h = HorizontalPath { pieces };
        let path = Path3::build(h, from, to, aircraft.r_v_m, aircraft.pitch_max_rad)?;
        if path.min_clearance(obstacles) >= 0.0 {
            let word = format!("{}B{}", t1.letter(), t2.letter());
            return Some(PlannedPath {
                path,
                word,
                avoids_obstacles: true,
            });
        }
        h_c -= 1000.0;
    }
    None
}

/// The middle of a CBC path from `p1` to `p2` (on one straight chord, the course along
/// it): straight where the chord is clear, a B-spline detour over each window where it
/// crosses discs. Windows reach `detour` beyond the blocked stretch so that the detour can
/// leave and rejoin the chord within the turn radius; a detour that fails is retried once
/// over a wider window. Keeping each SOCP local bounds its size by the obstacles', not by
/// the edge's length.
fn avoiding_middle(p1: &Pose2, p2: &Pose2, discs: &[Disc], r_h: f64) -> Option<Vec<Piece>> {
    let d = dist(p1.point(), p2.point());
    let u = p1.heading();
    let at = |t: f64| Pose2::at(p1.point() + u * t, p1.course);
    // Blocked stretches of the chord, widened, merged.
    let mut windows: Vec<(f64, f64)> = Vec::new();
    for c in discs {
        let rel = c.centre - p1.point();
        let along = rel.dot(&u);
        let lateral = rel.perp(&u).abs();
        if lateral >= c.radius {
            continue;
        }
        let half = (c.radius * c.radius - lateral * lateral).sqrt();
        let (a, b) = (along - half, along + half);
        if b <= 0.0 || a >= d {
            continue;
        }
        let detour = (2.0 * c.radius).max(2.5 * r_h);
        windows.push(((a - detour).max(0.0), (b + detour).min(d)));
    }
    windows.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for w in windows {
        match merged.last_mut() {
            Some(last) if w.0 <= last.1 => last.1 = last.1.max(w.1),
            _ => merged.push(w),
        }
    }
    if merged.is_empty() {
        return Some(vec![Piece::Line {
            start: *p1,
            length: d,
        }]);
    }
    let mut pieces = Vec::new();
    let mut t = 0.0;
    let mut k = 0;
    while k < merged.len() {
        let (a, b) = merged[k];
        let mut spline = None;
        // The next window not yet covered once this one is placed.
        let mut next = k + 1;
        'attempts: for widen in [1.0, 1.8] {
            let extra = (widen - 1.0) * (b - a);
            let (wa, mut wb) = ((a - extra).max(t), (b + extra).min(d));
            // A widened window that reaches into the next one takes it whole: clipping the
            // next at this one's end would leave it no room to leave the chord.
            let mut nx = k + 1;
            while nx < merged.len() && merged[nx].0 < wb {
                wb = wb.max(merged[nx].1);
                nx += 1;
            }
            let (q1, q2) = (at(wa), at(wb));
            let near: Vec<Disc> = discs
                .iter()
                .copied()
                .filter(|c| near_chord(c, &q1, &q2))
                .collect();
            for side in [0.0, 1.0, -1.0] {
                if let Some(sp) =
                    socp_spline::avoid(&q1, &q2, &near, r_h, side, &SplineSettings::default())
                {
                    spline = Some((sp, wa, wb));
                    next = nx;
                    break 'attempts;
                }
            }
        }
        let (spline, a, b) = spline?;
        if a > t {
            pieces.push(Piece::Line {
                start: at(t),
                length: a - t,
            });
        }
        pieces.push(Piece::Spline(Arc::new(spline)));
        t = b;
        k = next;
    }
    if d > t {
        pieces.push(Piece::Line {
            start: at(t),
            length: d - t,
        });
    }
    Some(pieces)
}

/// Whether a disc can matter for a middle segment between `a` and `b`: its centre lies
/// within radius + a lateral allowance (a third of the chord, at most 20 km) of the chord.
fn near_chord(d: &Disc, a: &Pose2, b: &Pose2) -> bool {
    let ab = b.point() - a.point();
    let rel = d.centre - a.point();
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        (rel.dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (rel - ab * t).norm() < d.radius + (l2.sqrt() / 3.0).min(20_000.0)
}
