//! Solving a leg: its mesh, the coarse-mesh start, both turn directions from the straight
//! line, the refinement re-solve of a leg whose flight misses its end, and the solution
//! with its verification and summary.

use super::guess::own_guess;
use super::steady::Steady;
use super::summary::summarize;
use super::*;

/// ε of the control penalty ε·∫((α̇/0.1)² + (μ̇/0.1)²) d(t/t_f) added to t_f/100 s (the
/// scaled objective) for the legs. α̇ and μ̇ enter the dynamics linearly, so without it the
/// singular arcs are flat directions of the NLP: the SQP drifts along them (slow tails) and
/// the node controls chatter, which the verification then sees as end error between nodes.
/// Measured on the 8 article legs: t_f rises by ≤ 0.006 s, the worst end error drops from
/// 14.5 m to 4.8 m. The throttle is not penalised.
pub const LEG_CONTROL_PENALTY: [f64; 3] = [1e-2, 1e-2, 0.0];

/// Longest interval (s) of the coarse mesh a leg is solved on first (`LegOptions::
/// coarse_start_interval_s`). On 128 legs from CI (docs/benchmarks.md) it cut the median
/// solve from 1014 to 630 ms; the optimum moved by more than 0.05 s on 28 legs, 26 of them
/// to a shorter t_f. 40 s and 60 s were faster on some classes but moved more legs to
/// worse optima (9 and 13) and left end errors up to 11.8 / 12.6 m.
pub const COARSE_START_S: f64 = 30.0;

/// The coarse solve's tolerances (violation, scaled dual infeasibility and
/// complementarity): its solution is only the real mesh's start.
pub const COARSE_TOL: f64 = 1e-4;

/// End error (m) above which a converged leg is refined (the target is ≤ 12 m).
pub const REFINE_ABOVE_M: f64 = 8.0;

/// LG points per interval of a leg's mesh. The prototype's 8 points per ≤ 10-s interval
/// (docs/prototype-notes.md) and 5 per ≤ 6.25 s put the same 0.8 nodes per second on a leg
/// long enough for more than `LegOptions::min_intervals` intervals (a shorter one gets 4 × 5
/// nodes, 4 × 8 before); with 5 each interval's block of the KKT system is smaller, and on
/// the article's and 120 random legs from CI the interior point took 69 instead of 102 s in
/// all, 128/128 converged and flyable, worst end error 4.2 m, mean t_f −0.002 %
/// (docs/benchmarks.md, decision 0027).
pub const POINTS_PER_INTERVAL: usize = 5;

/// Longest interval (s) per LG point: the mesh's node spacing (8 points per 10 s before,
/// 5 per 6.25 s now; `LegOptions::with_points`).
pub const SECONDS_PER_POINT: f64 = 1.25;

/// How a leg is meshed and solved.
#[derive(Debug, Clone)]
pub struct LegOptions {
    pub points_per_interval: usize,
    /// Intervals are at most this long at the guessed duration (`SECONDS_PER_POINT` per point).
    pub max_interval_s: f64,
    pub min_intervals: usize,
    /// The guessed duration is stretched by this factor when sizing the mesh, because
    /// guesses (SI above all) underestimate how long the turns take.
    pub duration_margin: f64,
    /// The duration the meshes are sized for; None: the guess's. The pipeline sets its CBC
    /// path's, so that every guess of a leg is solved on the same mesh and their t_f compare.
    pub mesh_duration_s: Option<f64>,
    pub obstacle_margin_m: f64,
    /// Solve first on a coarse mesh (intervals at most this long, same points per interval)
    /// and start the real mesh from that solution instead of the guess (from the guess
    /// if the coarse solve does not converge); None: off. Default `COARSE_START_S`.
    pub coarse_start_interval_s: Option<f64>,
    /// Mesh refinement: a converged leg whose independently integrated end point misses
    /// the target by more than this (m) is solved again on a mesh with 1.5× the intervals,
    /// started from its own solution; the re-solve is kept when it converges to the same
    /// optimum (t_f within 1 %) with a smaller end error. None: off.
    pub refine_above_m: Option<f64>,
    /// With a converged coarse start: consecutive intervals of the real mesh (and of the
    /// refinement's) merged, up to `STEADY_MERGE` into one, where the coarse solution flies
    /// steadily (`STEADY_SHARE`): a long cruise needs fewer nodes than the manoeuvres at its
    /// ends.
    pub merge_steady: bool,
    pub sqp: SqpSettings,
    /// Solve each mesh by the interior-point method (`crate::ipm`) instead of the SQP,
    /// falling back to the SQP where it fails.
    pub interior_point: Option<crate::ipm::IpmSettings>,
    pub integration: IntegrationSettings,
}

impl Default for LegOptions {
    fn default() -> Self {
        LegOptions {
            points_per_interval: POINTS_PER_INTERVAL,
            max_interval_s: SECONDS_PER_POINT * POINTS_PER_INTERVAL as f64,
            min_intervals: 4,
            duration_margin: 1.1,
            mesh_duration_s: None,
            obstacle_margin_m: 50.0,
            // With the interior point the coarse start costs little (median 505 vs 486 ms on
            // the article's and 30 random legs from CI) and keeps legs such as BAWO:75 of
            // the random study out of a worse optimum (100.22 s instead of 102.31 s).
            coarse_start_interval_s: Some(COARSE_START_S),
            refine_above_m: Some(REFINE_ABOVE_M),
            merge_steady: true,
            interior_point: Some(crate::ipm::IpmSettings::default()),
            sqp: SqpSettings {
                control_penalty: LEG_CONTROL_PENALTY.to_vec(),
                ..SqpSettings::default()
            },
            integration: IntegrationSettings::default(),
        }
    }
}

impl LegOptions {
    /// These options with `n` LG points per interval at the same node spacing (intervals of
    /// at most `SECONDS_PER_POINT` × n).
    pub fn with_points(self, n: usize) -> LegOptions {
        LegOptions {
            points_per_interval: n,
            max_interval_s: SECONDS_PER_POINT * n as f64,
            ..self
        }
    }

    /// One mesh solved by the chosen method: the interior point when set (with `sqp_after`
    /// the SQP where it fails: the SQP's statistics then include the interior point's), else
    /// the SQP.
    fn solve_mesh(
        &self,
        leg: &AircraftLeg,
        mesh: &Mesh,
        guess: &Guess,
        s: &SqpSettings,
        sqp_after: bool,
    ) -> GpmSolution {
        let Some(o) = &self.interior_point else {
            return solve(leg, mesh, guess, s);
        };
        let mut ipm = crate::ipm::solve_ipm(leg, mesh, guess, s, o);
        if ipm.status.is_converged() {
            return ipm;
        }
        ipm.stats.fallbacks += 1;
        // Feasibility first: at the guess's duration, then free from there. On short legs
        // with sharp turns the free t_f shrinks in the first iterations faster than the
        // trajectory becomes feasible and the line search stalls (docs/benchmarks.md
        // "Hard legs"). A solve that ran out of iterations did not stall: the SQP next.
        if matches!(ipm.status, SolveStatus::SolverFailed { .. }) {
            let fixed = crate::problem::FixedDuration {
                problem: leg,
                t_f: guess.t[guess.t.len() - 1] - guess.t[0],
            };
            let feasible = crate::ipm::solve_ipm(&fixed, mesh, guess, s, o);
            tracing::debug!(
                "interior point did not converge ({:?}); at the guess's duration t_f = {:.2} s: {:?}",
                ipm.status,
                fixed.t_f,
                feasible.status
            );
            ipm.stats.absorb(&feasible.stats);
            if feasible.status.is_converged() {
                let mut free = crate::ipm::solve_ipm(leg, mesh, &own_guess(&feasible), s, o);
                free.stats.absorb(&ipm.stats);
                if free.status.is_converged() {
                    return free;
                }
                ipm = free;
            }
        }
        if !sqp_after {
            return ipm;
        }
        tracing::debug!("interior point did not converge ({:?}); SQP", ipm.status);
        let t0 = std::time::Instant::now();
        let mut sqp = solve(leg, mesh, guess, s);
        tracing::debug!(
            "SQP after the interior point on {} intervals: {:?} in {:.0} ms",
            mesh.intervals(),
            sqp.status,
            t0.elapsed().as_secs_f64() * 1e3
        );
        sqp.stats.absorb(&ipm.stats);
        sqp
    }

    pub fn mesh_for(&self, duration_s: f64) -> Mesh {
        let k = (duration_s * self.duration_margin / self.max_interval_s).ceil() as usize;
        Mesh::uniform(k.max(self.min_intervals), self.points_per_interval)
    }
}

#[derive(Debug, Clone)]
pub struct LegSolution {
    pub gpm: GpmSolution,
    /// The problem solved (its domes: those that matter to the leg, `domes_near`).
    pub problem: AircraftLeg,
    pub verification: LegVerification,
    pub summary: LegSummary,
}

impl LegSolution {
    /// The leg's status (docs/cli.md): `converged` only when the solver converged and the
    /// flown trajectory passes every check; `not_flyable` when it converged but the flown
    /// trajectory fails one; else the solver's own (`iteration_limit`, `infeasible`,
    /// `solver_failed`). With the reason for any but `converged`.
    pub fn status(&self) -> (&'static str, Option<String>) {
        match &self.gpm.status {
            SolveStatus::Converged if self.verification.flyable() => ("converged", None),
            SolveStatus::Converged => ("not_flyable", Some(self.verification.failures.join("; "))),
            SolveStatus::IterationLimit => (
                "iteration_limit",
                Some("the iteration limit was reached before convergence".into()),
            ),
            SolveStatus::Infeasible { reason } => ("infeasible", Some(reason.clone())),
            SolveStatus::SolverFailed { reason } => ("solver_failed", Some(reason.clone())),
        }
    }

    pub fn is_converged(&self) -> bool {
        self.status().0 == "converged"
    }
}

/// Horizontal distance from a guess within which a dome is part of the leg's problem,
/// beyond its radius.
pub const DOME_REACH_M: f64 = 10_000.0;

/// The domes that matter to a leg: those that reach above the aircraft's floor and come
/// within `DOME_REACH_M` (plus their radius) of the guess horizontally, nearest first, at
/// most `MAX_PATH`. Any other dome the trajectory comes near is added afterwards
/// (`solve_leg`), and the verification checks every dome of the mission.
pub fn domes_near(ac: &Aircraft, obstacles: &[Obstacle], path: &[[f64; 8]]) -> Vec<Obstacle> {
    let mut near: Vec<(f64, Obstacle)> = obstacles
        .iter()
        .filter(|o| o.keep_out_radius(ac.h_min_m) > 0.0)
        .map(|o| {
            let d = path
                .iter()
                .map(|x| (x[X] - o.x_m).hypot(x[Y] - o.y_m))
                .fold(f64::INFINITY, f64::min);
            (d - o.radius_m, *o)
        })
        .filter(|(d, _)| *d <= DOME_REACH_M)
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(MAX_PATH);
    near.into_iter().map(|(_, o)| o).collect()
}

/// Solves one leg from a guess. The end course is unwrapped to the one nearest the guess's
/// final course (so the guess decides which way round the leg turns).
pub fn solve_leg(
    aircraft: &Aircraft,
    start: &StateRad,
    end: &StateRad,
    obstacles: &[Obstacle],
    guess: &InitialGuess,
    opts: &LegOptions,
) -> LegSolution {
    Started::new(aircraft, start, end, obstacles, guess, opts).finish(obstacles, opts)
}

/// A leg set up from its guess and solved on the coarse mesh: what the real mesh starts
/// from.
struct Started {
    leg: AircraftLeg,
    mesh: Mesh,
    /// The uniform mesh the real one came from (the same without steady stretches).
    uniform: Mesh,
    steady: Option<Steady>,
    first: Guess,
    coarse: Option<GpmSolution>,
}

impl Started {
    fn new(
        aircraft: &Aircraft,
        start: &StateRad,
        end: &StateRad,
        obstacles: &[Obstacle],
        guess: &InitialGuess,
        opts: &LegOptions,
    ) -> Started {
        let last = guess.states[guess.states.len() - 1];
        let mut end_u = *end;
        end_u.course = unwrap_course_near(end.course, last[PSI]);
        let mut start_u = *start;
        // The guess may carry the start course in another turn of 2π; follow it.
        start_u.course = unwrap_course_near(start.course, guess.states[0][PSI]);
        let leg = AircraftLeg {
            aircraft: *aircraft,
            start: start_u,
            end: end_u,
            obstacles: domes_near(aircraft, obstacles, &guess.states),
            margin_m: opts.obstacle_margin_m,
        };
        let duration = opts.mesh_duration_s.unwrap_or(guess.duration_s());
        let uniform = opts.mesh_for(duration);
        let mut mesh = uniform.clone();
        let mut steady = None;
        let mut first = guess.to_guess();
        let mut coarse = None;
        // The coarse start has no rows between the nodes: it only has to give the real mesh a
        // start, and those rows make its QPs slower.
        let fast = SqpSettings {
            between_margin: -1.0,
            violation_tol: COARSE_TOL,
            ..opts.sqp.clone()
        };
        let coarse_opts = LegOptions {
            interior_point: opts
                .interior_point
                .clone()
                .map(|o| crate::ipm::IpmSettings {
                    tol: COARSE_TOL,
                    ..o
                }),
            ..opts.clone()
        };
        if let Some(h) = opts.coarse_start_interval_s {
            let k = (duration * opts.duration_margin / h).ceil() as usize;
            let cm = Mesh::uniform(k.max(2), opts.points_per_interval);
            if cm.intervals() < mesh.intervals() {
                let c = coarse_opts.solve_mesh(&leg, &cm, &first, &fast, true);
                if c.status.is_converged() {
                    if opts.merge_steady {
                        let st = Steady::of(&leg, &c);
                        mesh = st.merge(mesh);
                        tracing::debug!(
                            "steady stretches merged: {} intervals instead of {}",
                            mesh.intervals(),
                            uniform.intervals()
                        );
                        steady = Some(st);
                    }
                    first = own_guess(&c);
                }
                coarse = Some(c);
            }
        }
        Started {
            leg,
            mesh,
            uniform,
            steady,
            first,
            coarse,
        }
    }

    /// The coarse solution's t_f when it converged.
    fn coarse_t_f(&self) -> Option<f64> {
        self.coarse
            .as_ref()
            .filter(|c| c.status.is_converged())
            .map(|c| c.t_f)
    }

    /// The real mesh from the coarse start, the domes the solve came near, the refinement.
    fn finish(self, obstacles: &[Obstacle], opts: &LegOptions) -> LegSolution {
        let Started {
            mut leg,
            mut mesh,
            uniform,
            mut steady,
            first,
            coarse,
        } = self;
        // After a coarse mesh that failed, the real mesh (from the guess) by the interior
        // point alone: on 16 of 16 such legs the SQP failed there too, in 10–22 s (decision 0030).
        let sqp_after = coarse.as_ref().is_none_or(|c| c.status.is_converged());
        let mut gpm = opts.solve_mesh(&leg, &mesh, &first, &opts.sqp, sqp_after);
        if let Some(c) = coarse {
            // Count the coarse solve in the totals: it is part of this leg's cost.
            gpm.stats.absorb_coarse(&c.stats);
        }
        let mut verification = verify_leg(&leg, &gpm, obstacles, &opts.integration);
        // A dome the solve left out (far from the guess) that the trajectory came near: solve
        // again with it, from this solution.
        let missed: Vec<Obstacle> = obstacles
            .iter()
            .filter(|o| !leg.obstacles.contains(o))
            .filter(|o| {
                verification
                    .dense
                    .x
                    .iter()
                    .any(|x| o.clearance([x[X], x[Y], x[H]]) < opts.obstacle_margin_m)
            })
            .cloned()
            .collect();
        if !missed.is_empty() && leg.obstacles.len() + missed.len() <= MAX_PATH {
            leg.obstacles.extend(missed);
            // The coarse solve did not know these domes: its steady stretches may be where the
            // detour around them goes, so the uniform mesh (and refinement) from here on.
            if steady.take().is_some() {
                mesh = uniform.clone();
            }
            let mut again = opts.solve_mesh(&leg, &mesh, &own_guess(&gpm), &opts.sqp, sqp_after);
            again.stats.absorb(&gpm.stats);
            gpm = again;
            verification = verify_leg(&leg, &gpm, obstacles, &opts.integration);
        }
        if let Some(limit) = opts.refine_above_m
            && gpm.status.is_converged()
            && (verification.end_position_error_m > limit || !verification.flyable())
        {
            tracing::debug!(
                "refining {}x{}: end error {:.2} m, failures {:?}",
                mesh.intervals(),
                opts.points_per_interval,
                verification.end_position_error_m,
                verification.failures
            );
            // 1.5× the uniform mesh's intervals, the steady stretches merged again.
            let fine = Mesh::uniform(
                (uniform.intervals() as f64 * 1.5).ceil() as usize,
                opts.points_per_interval,
            );
            let fine = match &steady {
                Some(st) => st.merge(fine),
                None => fine,
            };
            // Also one more point per gap where the polynomials are bounded: what a leg fails on
            // the flown checks is most often α between those points.
            let finer = SqpSettings {
                between_per_gap: opts.sqp.between_per_gap + 1,
                ..opts.sqp.clone()
            };
            let mut f = opts.solve_mesh(&leg, &fine, &own_guess(&gpm), &finer, true);
            f.stats.refine_qps = f.stats.qps;
            // Kept when it is the same optimum (t_f within 1 %) and flies better: flyable where
            // the first was not, else closer to the target.
            let same_optimum = (f.t_f - gpm.t_f).abs() <= 0.01 * gpm.t_f;
            let better = (f.status.is_converged() && same_optimum)
                .then(|| verify_leg(&leg, &f, obstacles, &opts.integration));
            let key = |v: &LegVerification| (!v.flyable(), v.end_position_error_m);
            match better {
                Some(v) if key(&v) < key(&verification) => {
                    f.stats.absorb(&gpm.stats);
                    gpm = f;
                    verification = v;
                }
                _ => gpm.stats.absorb(&f.stats),
            }
        }
        let summary = summarize(&leg, &verification.dense);
        LegSolution {
            gpm,
            problem: leg,
            verification,
            summary,
        }
    }
}

/// Solves a leg from the straight-line guess; when the course change exceeds 135° it also
/// tries the other way round and keeps the better (converged first, then shorter t_f).
/// Both ways are solved on the coarse mesh; when both converge there, only the one with
/// the shorter coarse t_f goes on to the real mesh (and the other only if that one fails).
pub fn solve_leg_si(
    aircraft: &Aircraft,
    start: &StateRad,
    end: &StateRad,
    obstacles: &[Obstacle],
    opts: &LegOptions,
) -> LegSolution {
    let (short, other) = end_course_candidates(start, end);
    let way = |course: f64| {
        let guess = straight_line_guess(start, end, course);
        Started::new(aircraft, start, end, obstacles, &guess, opts)
    };
    if (short - start.course).abs() <= 135f64.to_radians() {
        return way(short).finish(obstacles, opts);
    }
    let (a, b) = (way(short), way(other));
    let key = |s: &LegSolution| (!s.gpm.status.is_converged(), s.gpm.t_f);
    let (ta, tb) = (a.coarse_t_f(), b.coarse_t_f());
    tracing::debug!(
        "both turn directions from SI, on the coarse mesh: the shorter way t_f {ta:?}, the other {tb:?}"
    );
    if let (Some(ta), Some(tb)) = (ta, tb) {
        let (best, rest) = if tb < ta { (b, a) } else { (a, b) };
        let mut sol = best.finish(obstacles, opts);
        if sol.gpm.status.is_converged() {
            if let Some(c) = &rest.coarse {
                sol.gpm.stats.absorb_coarse(&c.stats);
            }
            return sol;
        }
        let mut other = rest.finish(obstacles, opts);
        if key(&other) < key(&sol) {
            other.gpm.stats.absorb(&sol.gpm.stats);
            return other;
        }
        sol.gpm.stats.absorb(&other.gpm.stats);
        return sol;
    }
    let (first, second) = (a.finish(obstacles, opts), b.finish(obstacles, opts));
    if key(&second) < key(&first) {
        second
    } else {
        first
    }
}
