//! The article's section 6.3: seeded random legs of the six scenario classes, each estimated
//! by SI, BI, VI, CI (and CR, the CBC path without CI's fit) and optimised by GPM from each.
//! One row per (leg, guess) is appended to `samples.csv` as it finishes, so a run can be
//! interrupted and resumed; the tables (Table 5, Figures 11 and 12) are computed from that
//! file alone. Random missions (3–7 UAVs, 10–34 targets) time stages 1 and 2.

use crate::ExperimentError;
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use uavmp_gpm::LegOptions;
use uavmp_model::random::{RandomMissionSpec, random_mission};
use uavmp_model::{Aircraft, Obstacle, StateRad};
use uavmp_paths::classes::{LegClass, RandomLeg, random_legs};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_paths::mission_graph;
use uavmp_pipeline::assignment::{CostTable, assign};
use uavmp_pipeline::legs::solve_leg_with;

mod tables;
pub use tables::{BEST_TOLERANCE_S, write_tables};

#[derive(Debug, Clone)]
pub struct RandomOptions {
    pub samples_per_class: usize,
    pub seed: u64,
    pub guesses: Vec<GuessKind>,
    /// Random missions timed through stages 1 and 2.
    pub missions: usize,
}

impl Default for RandomOptions {
    fn default() -> Self {
        RandomOptions {
            samples_per_class: 200,
            seed: 1,
            guesses: vec![
                GuessKind::Si,
                GuessKind::Bi,
                GuessKind::Vi,
                GuessKind::Ci,
                GuessKind::Cr,
            ],
            missions: 5,
        }
    }
}

pub const SAMPLES_HEADER: &str = "class,leg,guess,guess_ms,guess_length_m,status,t_f_s,qps,gpm_ms,end_error_m,flown_length_m,end_speed_error_mps,worst_bound,worst_bound_share,sample_error_m,sample_speed_error_mps";

/// One row of `samples.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub class: String,
    pub leg: usize,
    pub guess: String,
    pub guess_ms: f64,
    pub guess_length_m: f64,
    pub status: String,
    pub t_f_s: f64,
    pub qps: usize,
    pub gpm_ms: f64,
    pub end_error_m: f64,
    pub flown_length_m: f64,
    /// The flown trajectory's checks (docs/cli.md "verification").
    pub end_speed_error_mps: f64,
    pub worst_bound: String,
    pub worst_bound_share: f64,
    pub sample_error_m: f64,
    pub sample_speed_error_mps: f64,
}

impl Sample {
    fn csv(&self) -> String {
        format!(
            "{},{},{},{:.4},{:.3},{},{:.9},{},{:.3},{:.4},{:.3},{:.5},{},{:.6},{:.6},{:.7}",
            self.class,
            self.leg,
            self.guess,
            self.guess_ms,
            self.guess_length_m,
            self.status,
            self.t_f_s,
            self.qps,
            self.gpm_ms,
            self.end_error_m,
            self.flown_length_m,
            self.end_speed_error_mps,
            self.worst_bound,
            self.worst_bound_share,
            self.sample_error_m,
            self.sample_speed_error_mps
        )
    }

    fn parse(line: &str) -> Option<Sample> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 16 {
            return None;
        }
        Some(Sample {
            class: f[0].into(),
            leg: f[1].parse().ok()?,
            guess: f[2].into(),
            guess_ms: f[3].parse().ok()?,
            guess_length_m: f[4].parse().ok()?,
            status: f[5].into(),
            t_f_s: f[6].parse().ok()?,
            qps: f[7].parse().ok()?,
            gpm_ms: f[8].parse().ok()?,
            end_error_m: f[9].parse().ok()?,
            flown_length_m: f[10].parse().ok()?,
            end_speed_error_mps: f[11].parse().ok()?,
            worst_bound: f[12].into(),
            worst_bound_share: f[13].parse().ok()?,
            sample_error_m: f[14].parse().ok()?,
            sample_speed_error_mps: f[15].parse().ok()?,
        })
    }

    pub fn converged(&self) -> bool {
        self.status == "converged"
    }
}

/// Reads `samples.csv` (rows that do not parse — a line cut by an interruption — are skipped).
pub fn read_samples(path: &Path) -> Result<Vec<Sample>, ExperimentError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
    Ok(text.lines().skip(1).filter_map(Sample::parse).collect())
}

/// One leg of a study: its class's name, boundary states and domes.
#[derive(Debug, Clone)]
pub struct StudyLeg {
    pub class: String,
    pub from: StateRad,
    pub to: StateRad,
    pub obstacles: Vec<Obstacle>,
}

impl From<RandomLeg> for StudyLeg {
    fn from(l: RandomLeg) -> Self {
        StudyLeg {
            class: l.class.name().into(),
            from: l.from,
            to: l.to,
            obstacles: l.obstacles,
        }
    }
}

impl From<uavmp_paths::hard::HardLeg> for StudyLeg {
    fn from(l: uavmp_paths::hard::HardLeg) -> Self {
        StudyLeg {
            class: l.kind.name().into(),
            from: l.from,
            to: l.to,
            obstacles: l.obstacles,
        }
    }
}

/// The legs of each class, numbered as the samples are: class index × `per_class` + the
/// leg's index in its class (ids stay the same when a class yields fewer legs).
pub fn numbered<L: Into<StudyLeg>>(
    classes: impl IntoIterator<Item = Vec<L>>,
    per_class: usize,
) -> Vec<(usize, StudyLeg)> {
    classes
        .into_iter()
        .enumerate()
        .flat_map(|(ci, legs)| {
            legs.into_iter()
                .enumerate()
                .map(move |(k, l)| (ci * per_class + k, l.into()))
        })
        .collect()
}

fn run_sample(
    leg: &StudyLeg,
    id: usize,
    kind: GuessKind,
    ac: &Aircraft,
    opts: &LegOptions,
) -> Sample {
    // The guess is built from scratch (CI and CR plan their CBC path) so that its time is
    // the method's whole cost, as in the article's Table 5.
    let t0 = Instant::now();
    let guess = build(kind, &leg.from, &leg.to, &leg.obstacles, ac, None);
    let guess_ms = t0.elapsed().as_secs_f64() * 1e3;
    let class = leg.class.clone();
    let Ok(guess) = guess else {
        return Sample {
            class,
            leg: id,
            guess: kind.name().into(),
            guess_ms,
            guess_length_m: f64::NAN,
            status: "no_guess".into(),
            t_f_s: f64::NAN,
            qps: 0,
            gpm_ms: 0.0,
            end_error_m: f64::NAN,
            flown_length_m: f64::NAN,
            end_speed_error_mps: f64::NAN,
            worst_bound: "none".into(),
            worst_bound_share: f64::NAN,
            sample_error_m: f64::NAN,
            sample_speed_error_mps: f64::NAN,
        };
    };
    let guess_length_m = guess.length_m;
    let run = solve_leg_with(guess, &leg.from, &leg.to, &leg.obstacles, ac, opts);
    let out = run.output();
    Sample {
        class,
        leg: id,
        guess: kind.name().into(),
        guess_ms,
        guess_length_m,
        status: out.status.into(),
        t_f_s: out.t_f_s,
        qps: out.iterations,
        gpm_ms: run.solve_ms,
        end_error_m: out.verification.final_position_error_m,
        flown_length_m: run.flown_length_m(),
        end_speed_error_mps: out.verification.final_speed_error_mps,
        worst_bound: out.verification.worst_bound.name.into(),
        worst_bound_share: out.verification.worst_bound.share_of_range,
        sample_error_m: out.verification.max_sample_position_error_m,
        sample_speed_error_mps: out.verification.max_sample_speed_error_mps,
    }
}

/// What the random experiment wrote.
#[derive(Debug, Clone)]
pub struct RandomReport {
    pub files: Vec<PathBuf>,
    pub samples: usize,
    pub resumed: usize,
}

/// Runs (or resumes) the random study into `out`; `progress(done, total)` per sample.
pub fn run_random(
    out: &Path,
    opts: &RandomOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<RandomReport, ExperimentError> {
    // `samples_format` 2: the flown trajectory's columns (a folder of format-1 rows is
    // refused rather than mixed with them).
    let config = serde_json::json!({
        "samples_format": 2,
        "samples_per_class": opts.samples_per_class,
        "seed": opts.seed,
        "guesses": opts.guesses.iter().map(|g| g.name()).collect::<Vec<_>>(),
        "missions": opts.missions,
    });
    let ac = Aircraft::default();
    let n = opts.samples_per_class;
    let legs = numbered(LegClass::ALL.map(|c| random_legs(c, n, opts.seed, &ac)), n);
    let (config_file, samples_file, total, resumed) =
        run_study(out, &config, &legs, &opts.guesses, &ac, progress)?;
    let mut files = vec![config_file, samples_file.clone()];
    files.extend(missions_table(out, opts)?);
    let classes = LegClass::ALL.map(LegClass::name);
    files.extend(write_tables(out, &read_samples(&samples_file)?, &classes)?);
    Ok(RandomReport {
        files,
        samples: total,
        resumed,
    })
}

/// Runs (or resumes) every (leg, guess) sample of a study into `out/samples.csv`, after
/// checking that `out/config.json` (written on the first run) holds the same `config`.
/// Returns the two files, the number of samples and how many were already done.
pub(crate) fn run_study(
    out: &Path,
    config: &serde_json::Value,
    legs: &[(usize, StudyLeg)],
    guesses: &[GuessKind],
    ac: &Aircraft,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(PathBuf, PathBuf, usize, usize), ExperimentError> {
    std::fs::create_dir_all(out).map_err(|e| ExperimentError::io(out, e))?;
    let config_file = out.join("config.json");
    if config_file.exists() {
        let old = std::fs::read_to_string(&config_file)
            .map_err(|e| ExperimentError::io(&config_file, e))?;
        let old: serde_json::Value = serde_json::from_str(&old)
            .map_err(|e| ExperimentError::Input(format!("{}: {e}", config_file.display())))?;
        if &old != config {
            return Err(ExperimentError::Input(format!(
                "{} holds a run with other settings ({old}); use another --out or the same settings to resume",
                config_file.display()
            )));
        }
    } else {
        crate::write_text(&config_file, &config.to_string())?;
    }
    let samples_file = out.join("samples.csv");
    let done_rows = read_samples(&samples_file)?;
    let done: BTreeSet<(usize, String)> =
        done_rows.iter().map(|s| (s.leg, s.guess.clone())).collect();
    if !samples_file.exists() {
        crate::write_text(&samples_file, &format!("{SAMPLES_HEADER}\n"))?;
    } else {
        // Cut a partial last line left by an interruption, so appends start on a new line.
        let text = std::fs::read_to_string(&samples_file)
            .map_err(|e| ExperimentError::io(&samples_file, e))?;
        if !text.ends_with('\n') {
            let keep = text.rfind('\n').map_or(0, |i| i + 1);
            crate::write_text(&samples_file, &text[..keep])?;
        }
    }
    let mut jobs = Vec::new();
    for (id, leg) in legs {
        for &g in guesses {
            if !done.contains(&(*id, g.name().to_string())) {
                jobs.push((*id, leg, g));
            }
        }
    }
    let total = jobs.len() + done.len();
    let file = Mutex::new(
        std::fs::OpenOptions::new()
            .append(true)
            .open(&samples_file)
            .map_err(|e| ExperimentError::io(&samples_file, e))?,
    );
    let finished = std::sync::atomic::AtomicUsize::new(done.len());
    let leg_opts = LegOptions::default();
    let write_err: Mutex<Option<ExperimentError>> = Mutex::new(None);
    progress(done.len(), total);
    jobs.par_iter().for_each(|(id, leg, g)| {
        let s = run_sample(leg, *id, *g, ac, &leg_opts);
        let mut f = file.lock().expect("no panics while holding the file");
        if let Err(e) = writeln!(f, "{}", s.csv()).and_then(|_| f.flush()) {
            *write_err.lock().expect("unpoisoned") = Some(ExperimentError::io(&samples_file, e));
        }
        drop(f);
        progress(
            finished.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1,
            total,
        );
    });
    if let Some(e) = write_err.into_inner().expect("unpoisoned") {
        return Err(e);
    }
    Ok((config_file, samples_file, total, done.len()))
}

/// The study's `count` random missions from `seed` on: 3 UAVs × 10 targets up to 7 × 34,
/// half as many domes as targets, seeds `seed`, `seed + 1`, … (`missions.csv`; also the
/// stage-2 peer bench's missions).
pub fn study_missions(count: usize, seed: u64) -> Vec<RandomMissionSpec> {
    let steps = count.max(2).saturating_sub(1).max(1);
    (0..count)
        .map(|k| {
            let targets = (10 + (k * 24) / steps).min(34);
            RandomMissionSpec {
                uavs: (3 + (k * 4) / steps).min(7),
                targets,
                obstacles: targets / 2,
                seed: seed + k as u64,
            }
        })
        .collect()
}

fn missions_table(out: &Path, opts: &RandomOptions) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut t = String::from(
        "mission,uavs,targets,obstacles,edges,edges_ms,assign_ms,objective_s,proven_optimal\n",
    );
    for spec in study_missions(opts.missions, opts.seed) {
        let m = random_mission(&spec);
        let t0 = Instant::now();
        let edges = mission_graph(&m);
        let edges_ms = t0.elapsed().as_secs_f64() * 1e3;
        let t1 = Instant::now();
        let a = assign(&m, &CostTable::new(&edges), 1.0, opts.seed)
            .map_err(|e| ExperimentError::Plan(e.to_string()))?;
        let assign_ms = t1.elapsed().as_secs_f64() * 1e3;
        writeln!(
            t,
            "{},{},{},{},{},{:.1},{:.1},{:.3},{}",
            m.name,
            m.uavs.len(),
            m.targets.len(),
            m.obstacles.len(),
            edges.len(),
            edges_ms,
            assign_ms,
            a.objective,
            a.proven_optimal
        )
        .unwrap();
    }
    let f = out.join("missions.csv");
    crate::write_text(&f, &t)?;
    Ok(vec![f])
}
