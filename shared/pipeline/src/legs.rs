//! Stage 3 in the pipeline: a leg's initial guess (SI, BI, VI, CI or CR from stage 1),
//! its GPM solve, its verification, and the LEG output document of `uavmp leg`
//! (docs/cli.md): the solver's nodes, the flown control history and its ≤ 1 s samples in SI
//! units and radians, columns named.

use serde::{Deserialize, Serialize};
use std::time::Instant;
use uavmp_gpm::{InitialGuess, LegOptions, LegSolution, Trajectory, solve_leg};
use uavmp_model::{
    Aircraft, AircraftOverrides, CONTROL_NAMES, InputError, Obstacle, PathRequest, Problem,
    STATE_NAMES, State, StateRad, parse_json,
};
use uavmp_paths::PlannedPath;
use uavmp_paths::guess::{GuessKind, TimedGuess, build};

/// The LEG request file of `uavmp leg`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegRequest {
    pub from: State,
    pub to: State,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    #[serde(default)]
    pub aircraft: AircraftOverrides,
    #[serde(default = "default_guess")]
    pub initial_guess: String,
    /// LG points per mesh interval.
    #[serde(default = "default_nodes")]
    pub nodes: usize,
}

fn default_guess() -> String {
    "ci".into()
}
fn default_nodes() -> usize {
    LegOptions::default().points_per_interval
}

/// Smallest and largest LG points per interval accepted.
pub const NODES_RANGE: (usize, usize) = (3, 30);

impl LegRequest {
    pub fn parse(source_name: &str, text: &str) -> Result<Self, InputError> {
        let req: LegRequest = parse_json(source_name, text)?;
        let path = PathRequest {
            from: req.from,
            to: req.to,
            obstacles: req.obstacles.clone(),
            aircraft: req.aircraft.clone(),
        };
        let mut problems = match path.validate(source_name) {
            Ok(()) => Vec::new(),
            Err(e) => e.problems,
        };
        if GuessKind::parse(&req.initial_guess).is_none() {
            problems.push(Problem {
                path: "initial_guess".into(),
                message: format!("\"{}\" is not one of si, bi, vi, ci, cr", req.initial_guess),
            });
        }
        if !(NODES_RANGE.0..=NODES_RANGE.1).contains(&req.nodes) {
            problems.push(Problem {
                path: "nodes".into(),
                message: format!(
                    "{} LG points per interval is outside [{}, {}]",
                    req.nodes, NODES_RANGE.0, NODES_RANGE.1
                ),
            });
        }
        if problems.is_empty() {
            Ok(req)
        } else {
            Err(InputError {
                source_name: source_name.into(),
                problems,
            })
        }
    }

    pub fn guess_kind(&self) -> GuessKind {
        GuessKind::parse(&self.initial_guess).unwrap_or(GuessKind::Ci)
    }
}

/// Time series with named columns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    pub t_s: Vec<f64>,
    pub state: Vec<Vec<f64>>,
    pub control: Vec<Vec<f64>>,
}

impl From<&Trajectory> for Series {
    fn from(t: &Trajectory) -> Self {
        Series {
            t_s: t.t.clone(),
            state: t.x.clone(),
            control: t.u.clone(),
        }
    }
}

/// The flown trajectory's checks (docs/cli.md "verification"): the control history
/// integrated from the initial state by adaptive Runge–Kutta, checked on a 0.1-s grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VerificationOutput {
    /// Distance of the flown end point from the target.
    pub final_position_error_m: f64,
    pub final_speed_error_mps: f64,
    pub final_course_error_deg: f64,
    /// Worst miss of the next sample by a 1-s sample interval integrated from its sample.
    pub max_sample_position_error_m: f64,
    pub max_sample_speed_error_mps: f64,
    /// Worst excursion of a state or control beyond its bounds on the grid.
    pub worst_bound: BoundOutput,
    /// Smallest true clearance from any dome of the mission on the grid; null without domes.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Every check passed; else `failures` says which, with numbers.
    pub flyable: bool,
    pub failures: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundOutput {
    /// A state or control name, "none" when every value is inside.
    pub name: &'static str,
    /// Beyond the bound in the variable's unit (m, m/s, rad, rad/s, 1).
    pub amount: f64,
    pub share_of_range: f64,
    pub t_s: f64,
}

/// What is flown: piecewise-constant controls, `control[i]` from `t_s[i]` to `t_s[i+1]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlHistoryOutput {
    /// Always "previous" (zero-order hold: the value at the last breakpoint at or before t).
    pub interpolation: &'static str,
    pub t_s: Vec<f64>,
    pub control: Vec<Vec<f64>>,
}

/// The LEG output document.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegOutput {
    pub status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    pub t_f_s: f64,
    /// Solver iterations: the interior point's, and the QPs of the SQP where it was the
    /// fallback (docs/cli.md).
    pub iterations: usize,
    pub solve_ms: f64,
    pub initial_guess: &'static str,
    /// Duration of the initial guess and length of the path it follows.
    pub guess_duration_s: f64,
    pub guess_length_m: f64,
    /// Present when the leg did not converge from stage 1's CBC path and its guess was
    /// planned again with wider turns: their radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guess_turn_radius_m: Option<f64>,
    pub mesh: String,
    pub state_names: [&'static str; 8],
    pub control_names: [&'static str; 3],
    /// The solver's collocation nodes (its own states and controls).
    pub nodes: Series,
    /// The flown trajectory at ≤ 1-s samples: states integrated over `control_history`.
    pub samples: Series,
    pub control_history: ControlHistoryOutput,
    pub verification: VerificationOutput,
    /// The flight's character (the article's findings): dive, top speed, throttle, end speed.
    pub flight: FlightSummary,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightSummary {
    pub dive_below_start_m: f64,
    pub max_speed_mps: f64,
    pub full_throttle_share: f64,
    pub end_speed_mps: f64,
}

/// The guess as GPM takes it (states only; the controls follow from the first solve).
pub fn to_gpm_guess(g: &TimedGuess) -> InitialGuess {
    InitialGuess {
        t_s: g.t_s.clone(),
        states: g.states.clone(),
        controls: None,
    }
}

/// A solved leg with the guess it started from.
pub struct LegRun {
    pub guess: TimedGuess,
    pub solution: LegSolution,
    pub solve_ms: f64,
    /// The turn radius (m) the CBC path of `guess` was planned on again when the leg did not
    /// converge from stage 1's (`WIDER_TURNS`); None when it started from stage 1's.
    pub guess_turn_radius_m: Option<f64>,
}

/// Solves one leg from the guess of `kind` (the CBC path `cbc` is reused for CI/CR when given).
pub fn solve_leg_from(
    kind: GuessKind,
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
    cbc: Option<&PlannedPath>,
    opts: &LegOptions,
) -> Result<LegRun, uavmp_paths::NoPath> {
    let guess = build(kind, from, to, obstacles, aircraft, cbc)?;
    Ok(solve_leg_with(guess, from, to, obstacles, aircraft, opts))
}

/// Where a leg from a CBC guess (CI, CR) does not converge, its CBC path is planned again
/// with turns this many times wider than the tightest the aircraft can fly at the higher
/// end's altitude (`Aircraft::min_turn_radius_m`, at least stage 1's r_h), in this order, and
/// solved from each until one converges. Stage 1's r_h = 3 km is that tightest turn at 4.5 km
/// altitude and tighter than it higher up, so on short legs, where the turns are the leg,
/// its path is one the aircraft cannot fly, and the solver's t_f collapses without reaching
/// a feasible point (docs/decisions/0024). The edge costs keep r_h.
pub const WIDER_TURNS: [f64; 2] = [1.4, 2.0];

/// Solves one leg from a guess already built; `solve_ms` times the GPM solve with its
/// verification, any mesh refinement and any re-planned guess (not the first guess).
pub fn solve_leg_with(
    guess: TimedGuess,
    from: &StateRad,
    to: &StateRad,
    obstacles: &[Obstacle],
    aircraft: &Aircraft,
    opts: &LegOptions,
) -> LegRun {
    let t0 = Instant::now();
    // Every guess of a leg is solved on the mesh CI's would get (its CBC path's duration), so
    // that their t_f compare: on their own shorter meshes SI and BI "beat" CI by > 0.1 s
    // through the coarser discretisation (docs/results.md "Both turn directions").
    let same_mesh;
    let opts = match (guess.kind, opts.mesh_duration_s) {
        (GuessKind::Si | GuessKind::Bi | GuessKind::Vi, None) => {
            match build(GuessKind::Ci, from, to, obstacles, aircraft, None) {
                Ok(ci) => {
                    same_mesh = LegOptions {
                        mesh_duration_s: Some(ci.duration_s()),
                        ..opts.clone()
                    };
                    &same_mesh
                }
                Err(_) => opts,
            }
        }
        _ => opts,
    };
    let solution = solve_leg(aircraft, from, to, obstacles, &to_gpm_guess(&guess), opts);
    let mut run = LegRun {
        guess,
        solution,
        solve_ms: 0.0,
        guess_turn_radius_m: None,
    };
    if !run.solution.is_converged() && matches!(run.guess.kind, GuessKind::Ci | GuessKind::Cr) {
        let tightest = aircraft
            .min_turn_radius_m(from.h.max(to.h))
            .max(aircraft.r_h_m);
        for factor in WIDER_TURNS {
            let wide = Aircraft {
                r_h_m: factor * tightest,
                ..*aircraft
            };
            let Ok(g) = build(run.guess.kind, from, to, obstacles, &wide, None) else {
                continue;
            };
            let s = solve_leg(aircraft, from, to, obstacles, &to_gpm_guess(&g), opts);
            tracing::debug!(
                "guess re-planned with {:.0}-m turns: {}",
                wide.r_h_m,
                s.status().0
            );
            if s.is_converged() {
                run = LegRun {
                    guess: g,
                    solution: s,
                    solve_ms: 0.0,
                    guess_turn_radius_m: Some(wide.r_h_m),
                };
                break;
            }
        }
    }
    run.solve_ms = t0.elapsed().as_secs_f64() * 1e3;
    run
}

impl LegRun {
    /// Length flown by the verified (independently integrated) trajectory, m.
    pub fn flown_length_m(&self) -> f64 {
        let x = &self.solution.verification.dense.x;
        x.windows(2)
            .map(|w| {
                ((w[1][0] - w[0][0]).powi(2)
                    + (w[1][1] - w[0][1]).powi(2)
                    + (w[1][2] - w[0][2]).powi(2))
                .sqrt()
            })
            .sum()
    }

    pub fn output(&self) -> LegOutput {
        let s = &self.solution;
        let v = &s.verification;
        let (status, reason) = s.status();
        LegOutput {
            status,
            reason,
            t_f_s: s.gpm.t_f,
            iterations: s.gpm.stats.qps,
            solve_ms: self.solve_ms,
            initial_guess: self.guess.kind.name(),
            guess_duration_s: self.guess.duration_s(),
            guess_length_m: self.guess.length_m,
            guess_turn_radius_m: self.guess_turn_radius_m,
            mesh: format!(
                "{} intervals × {} LG points",
                s.gpm.intervals.len(),
                s.gpm.intervals.first().map_or(0, |i| i.u.len())
            ),
            state_names: STATE_NAMES,
            control_names: CONTROL_NAMES,
            nodes: Series::from(&s.gpm.nodes()),
            samples: Series::from(&v.samples),
            control_history: ControlHistoryOutput {
                interpolation: "previous",
                t_s: v.history.t_s.clone(),
                control: v.history.u.clone(),
            },
            verification: VerificationOutput {
                final_position_error_m: v.end_position_error_m,
                final_speed_error_mps: v.end_speed_error_mps,
                final_course_error_deg: v.end_course_error_rad.to_degrees(),
                max_sample_position_error_m: v.max_sample_position_error_m,
                max_sample_speed_error_mps: v.max_sample_speed_error_mps,
                worst_bound: BoundOutput {
                    name: v.worst_bound.name,
                    amount: v.worst_bound.amount,
                    share_of_range: v.worst_bound.share,
                    t_s: v.worst_bound.t_s,
                },
                min_obstacle_clearance_m: v
                    .min_obstacle_clearance_m
                    .is_finite()
                    .then_some(v.min_obstacle_clearance_m),
                flyable: v.flyable(),
                failures: v.failures.clone(),
            },
            flight: FlightSummary {
                dive_below_start_m: s.summary.min_altitude_below_start_m,
                max_speed_mps: s.summary.max_speed_mps,
                full_throttle_share: s.summary.full_throttle_share,
                end_speed_mps: s.summary.end_speed_mps,
            },
        }
    }
}

/// Runs a LEG request: the leg of `uavmp leg`.
pub fn run_leg_request(req: &LegRequest) -> Result<LegOutput, uavmp_paths::NoPath> {
    let ac = req.aircraft.apply(&Aircraft::default());
    let opts = LegOptions::default().with_points(req.nodes);
    let run = solve_leg_from(
        req.guess_kind(),
        &req.from.to_rad(),
        &req.to.to_rad(),
        &req.obstacles,
        &ac,
        None,
        &opts,
    )?;
    Ok(run.output())
}
