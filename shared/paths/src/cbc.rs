//! The CBC planner (SPEC.md stage 1): the shortest clear path among the six Dubins words
//! and, where they cross a keep-out, the four "C-B-C" paths whose straight middle is
//! replaced by an obstacle-avoiding B-spline. Candidates are taken in order of a lower
//! bound on their length, so most edges solve no SOCP at all and obstacle edges few.

use crate::dubins::{self, Word};
use crate::geom::Pose2;
use crate::horizontal::{HorizontalPath, Piece};
use crate::path3d::Path3;
use crate::socp_spline::{self, Disc, SplineSettings};
use std::sync::Arc;
use uavmp_model::{Aircraft, Obstacle, StateRad};

/// Extra clearance (m) given to the keep-out discs the spline is planned around.
pub const SPLINE_MARGIN_M: f64 = 30.0;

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
    let (p0, p1) = (pose(from), pose(to));
    let r_h = aircraft.r_h_m;
    let build =
        |h: HorizontalPath| Path3::build(h, from, to, aircraft.r_v_m, aircraft.pitch_max_rad);
    let mut dubins_paths: Vec<(Word, Path3)> = dubins::all_paths(&p0, &p1, r_h)
        .iter()
        .filter_map(|d| build(HorizontalPath::from_dubins(d)).map(|p| (d.word, p)))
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
    // CBC candidates: the blocked CSC words, shortest lower bound first (a B-spline middle
    // is never shorter than the straight one it replaces).
    let mut candidates: Vec<(Word, Path3)> = blocked
        .into_iter()
        .filter(|(w, _)| matches!(w, Word::Lsl | Word::Lsr | Word::Rsl | Word::Rsr))
        .collect();
    candidates.sort_by(|a, b| a.1.length_h().total_cmp(&b.1.length_h()));
    let mut tried = 0;
    for (_, dubins_3d) in candidates {
        if best
            .as_ref()
            .is_some_and(|b| b.length_m() <= dubins_3d.length_h())
        {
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
                    centre: [o.x_m, o.y_m],
                    radius: r + SPLINE_MARGIN_M,
                })
            })
            .filter(|d| near_chord(d, &p_exit, &p_entry))
            .collect();
        let spline = socp_spline::avoid(
            &p_exit,
            &p_entry,
            &discs,
            aircraft.r_h_m,
            &SplineSettings::default(),
        )?;
        let h = HorizontalPath {
            pieces: vec![first.clone(), Piece::Spline(Arc::new(spline)), last.clone()],
        };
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

/// Whether a disc can matter for a middle segment between `a` and `b`: its centre lies
/// within radius + half the chord of the chord's midpoint.
fn near_chord(d: &Disc, a: &Pose2, b: &Pose2) -> bool {
    let mid = [(a.x + b.x) / 2.0, (a.y + b.y) / 2.0];
    let half = ((a.x - b.x).hypot(a.y - b.y)) / 2.0;
    (d.centre[0] - mid[0]).hypot(d.centre[1] - mid[1]) < d.radius + half * 1.2
}
