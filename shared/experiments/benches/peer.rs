//! Peer benchmark (docs/benchmarks.md "Peer: CasADi + FATROP / IPOPT"): our stage-3 leg
//! solver against CasADi on the same legs, side by side in one run.
//!
//! `cargo bench -p uavmp-experiments --bench peer -- [--legs article|random|all|hard]
//! [--random-per-class K] [--hard-per-kind K] [--guess si|ci] [--seed S] [--n 100]
//! [--rk4-steps 1] [--constr-tol TOL] [--out CSV]`
//!
//! Default: the article's 8 legs and 5 random legs per class of the article's six (seed 1,
//! `uavmp_paths::classes::random_legs`); `--legs hard`: the three hand-made hard legs of
//! `uavmp_gpm::hand_made_hard_legs` and K seeded legs per kind of `uavmp_paths::hard` (default 4).
//! Each leg is solved by ours
//! (`uavmp_gpm::solve_leg_si`, default `LegOptions`, from the straight-line guess SI), then
//! all legs by shared/experiments/peer/casadi_legs.py in a venv under the target directory
//! (`target/tmp/peer-venv`, CasADi pinned to `CASADI_VERSION` from PyPI): the same problem by
//! direct multiple shooting (N intervals, RK4, piecewise-constant controls) with FATROP and
//! IPOPT on generated C code and IPOPT on CasADi's own evaluation. Both sides start from the
//! same straight-line guess and, as `solve_leg_si` does, from both turn directions when the
//! course change exceeds 135° (keeping the better; the times add up). Ours is timed before
//! and after the CasADi side and its time is the mean of the two, so that a drift of the
//! machine's speed during the run cancels in the ratio as far as it is linear. The trajectory each
//! CasADi solver returns is flown by our own check (`flight_check::verify_flight`, its
//! control history held piecewise constant over the N intervals), so "flyable" means the same
//! on both sides. `--guess ci`: ours as `uavmp plan` solves a leg (from the CBC path,
//! `uavmp_pipeline::legs::solve_leg_from`), CasADi from the guess ours started from.
//! Without python3, pip or the network it prints `SKIPPED: <reason>`, exits 0.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;
use uavmp_gpm::aircraft_leg::{
    PSI, domes_near, end_course_candidates, state_vector, unwrap_course_near,
};
use uavmp_gpm::flight_check::verify_flight;
use uavmp_gpm::flown::ControlHistory;
use uavmp_gpm::{
    AircraftLeg, IntegrationSettings, LegOptions, LegSpec, OcpProblem, article_legs, solve_leg_si,
    straight_line_guess,
};
use uavmp_model::{Aircraft, Obstacle, StateRad};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::hard::{HardKind, hard_legs};
use uavmp_pipeline::legs::solve_leg_from;

/// The CasADi release installed into the venv (its PyPI wheel ships the FATROP and IPOPT
/// plugins; the bench checks both before it starts).
const CASADI_VERSION: &str = "3.8.2";
/// Relative t_f agreement counted in the summary.
const TF_AGREE: f64 = 0.0005;
const SOLVERS: [&str; 3] = ["fatrop_cg", "ipopt_cg", "ipopt"];

struct Args {
    legs: String,
    per_class: usize,
    /// Seeded legs per kind of `uavmp_paths::hard` with `--legs hard`.
    hard_per_kind: usize,
    /// The guess both sides start from: "si" (the straight line) or "ci" (the CBC path, as
    /// `uavmp plan` does; CasADi then gets the guess ours started from, re-planned turns
    /// included).
    guess: String,
    seed: u64,
    n: usize,
    rk4_steps: usize,
    constr_tol: Option<f64>,
    out: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        legs: "all".into(),
        per_class: 5,
        hard_per_kind: 4,
        guess: "si".into(),
        seed: 1,
        n: 100,
        rk4_steps: 1,
        constr_tol: None,
        out: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        // cargo bench passes --bench to every bench binary.
        if k == "--bench" {
            continue;
        }
        let mut val = || it.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--legs" => a.legs = val()?,
            "--random-per-class" => {
                a.per_class = val()?.parse().map_err(|e| format!("{k}: {e}"))?
            }
            "--seed" => a.seed = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--hard-per-kind" => {
                a.hard_per_kind = val()?.parse().map_err(|e| format!("{k}: {e}"))?
            }
            "--guess" => a.guess = val()?,
            "--n" => a.n = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--rk4-steps" => a.rk4_steps = val()?.parse().map_err(|e| format!("{k}: {e}"))?,
            "--constr-tol" => a.constr_tol = Some(val()?.parse().map_err(|e| format!("{k}: {e}"))?),
            "--out" => a.out = Some(PathBuf::from(val()?)),
            "-h" | "--help" => {
                println!(
                    "peer [--legs article|random|all|hard] [--random-per-class K] [--hard-per-kind K] [--guess si|ci] [--seed S] [--n N] [--rk4-steps M] [--constr-tol TOL] [--out CSV]"
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if !["article", "random", "all", "hard"].contains(&a.legs.as_str()) {
        return Err(format!("--legs {}: article, random, all or hard", a.legs));
    }
    if !["si", "ci"].contains(&a.guess.as_str()) {
        return Err(format!("--guess {}: si or ci", a.guess));
    }
    if a.n < 2 || a.rk4_steps < 1 {
        return Err("--n ≥ 2 and --rk4-steps ≥ 1".into());
    }
    Ok(a)
}

/// The workspace's target directory: CARGO_TARGET_DIR, else the first ancestor of this
/// executable (target/release/deps/peer-…) that holds cargo's CACHEDIR.TAG.
fn target_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().expect("the bench's own path");
    exe.ancestors()
        .find(|p| p.join("CACHEDIR.TAG").exists())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| {
            exe.ancestors()
                .nth(3)
                .expect("target/…/deps/exe")
                .to_path_buf()
        })
}

fn skip(reason: &str) -> ! {
    println!("SKIPPED: {reason}");
    std::process::exit(0);
}

/// The venv's python with CasADi `CASADI_VERSION` whose FATROP and IPOPT plugins solve a
/// tiny NLP; made on first use. `scratch`: the probe's working directory (FATROP's CasADi
/// interface writes a file there).
fn ensure_venv(target: &Path, scratch: &Path) -> Result<PathBuf, String> {
    let venv = target.join("tmp").join("peer-venv");
    let py = venv.join("bin").join("python");
    let probe = format!(
        "import casadi as ca\n\
         assert ca.__version__ == '{CASADI_VERSION}', ca.__version__\n\
         x = ca.SX.sym('x', 2)\n\
         nlp = {{'x': x, 'f': (x[0] - 1)**2 + x[1]**2, 'g': x[0] + x[1]}}\n\
         for s in ('fatrop', 'ipopt'):\n\
         \x20   o = {{'print_time': False, s: {{'print_level': 0}}}}\n\
         \x20   r = ca.nlpsol('s', s, nlp, o)(x0=[0, 0], lbg=0.5, ubg=0.5)\n\
         \x20   assert abs(float(r['x'][0]) - 0.75) < 1e-6, (s, r['x'])\n"
    );
    let ok = |py: &Path| {
        Command::new(py)
            .args(["-c", &probe])
            .current_dir(scratch)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if py.exists() && ok(&py) {
        return Ok(py);
    }
    let python3 = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    if !Command::new(&python3)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
    {
        return Err(format!("no {python3} on PATH"));
    }
    std::fs::create_dir_all(venv.parent().expect("tmp")).map_err(|e| e.to_string())?;
    if !py.exists() {
        eprintln!("peer: creating {}", venv.display());
        let out = Command::new(&python3)
            .args(["-m", "venv"])
            .arg(&venv)
            .output()
            .map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(format!(
                "{python3} -m venv failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    eprintln!(
        "peer: pip install casadi=={CASADI_VERSION} into {}",
        venv.display()
    );
    let out = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--quiet",
            &format!("casadi=={CASADI_VERSION}"),
        ])
        .output()
        .map_err(|e| format!("pip: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "pip install casadi=={CASADI_VERSION} failed: {}",
            err.trim().lines().last().unwrap_or("")
        ));
    }
    if !ok(&py) {
        return Err(format!(
            "casadi {CASADI_VERSION} installed but its fatrop or ipopt plugin does not solve a test NLP"
        ));
    }
    Ok(py)
}

/// One start of a leg: the guess and the boundary states and domes it implies, as
/// `uavmp_gpm::solve_leg` sets them up.
struct Start {
    start: StateRad,
    end: StateRad,
    domes: Vec<Obstacle>,
    guess: uavmp_gpm::InitialGuess,
}

struct Leg {
    name: String,
    class: String,
    spec: LegSpec,
    starts: Vec<Start>,
}

/// The straight-line guesses `solve_leg_si` starts from: the short turn, and the other way
/// round too when the short one turns more than 135°.
fn starts_of(spec: &LegSpec) -> Vec<Start> {
    let (short, other) = end_course_candidates(&spec.start, &spec.end);
    let mut courses = vec![short];
    if (short - spec.start.course).abs() > 135f64.to_radians() {
        courses.push(other);
    }
    courses
        .into_iter()
        .map(|c| start_of(spec, straight_line_guess(&spec.start, &spec.end, c)))
        .collect()
}

/// The start `uavmp_gpm::solve_leg` makes of a guess: courses unwrapped to the guess's, the
/// domes near it.
fn start_of(spec: &LegSpec, guess: uavmp_gpm::InitialGuess) -> Start {
    let last = guess.states[guess.states.len() - 1];
    let mut end = spec.end;
    end.course = unwrap_course_near(spec.end.course, last[PSI]);
    let mut start = spec.start;
    start.course = unwrap_course_near(spec.start.course, guess.states[0][PSI]);
    Start {
        start,
        end,
        domes: domes_near(&spec.aircraft, &spec.obstacles, &guess.states),
        guess,
    }
}

/// A leg of a class (its name "CLASS:K") between two states, default aircraft.
fn seeded_leg(
    class: &str,
    k: usize,
    from: StateRad,
    to: StateRad,
    obstacles: Vec<Obstacle>,
) -> Leg {
    let spec = LegSpec {
        name: format!("{class}:{k}"),
        aircraft: Aircraft::default(),
        start: from,
        end: to,
        obstacles,
    };
    Leg {
        name: spec.name.clone(),
        class: class.into(),
        starts: starts_of(&spec),
        spec,
    }
}

fn named_leg(spec: LegSpec, class: &str) -> Leg {
    Leg {
        name: spec.name.clone(),
        class: class.into(),
        starts: starts_of(&spec),
        spec,
    }
}

fn legs_of(a: &Args) -> Vec<Leg> {
    let mut out = Vec::new();
    let ac = Aircraft::default();
    if a.legs == "hard" {
        out.extend(
            uavmp_gpm::hand_made_hard_legs()
                .into_iter()
                .map(|s| named_leg(s, "hard")),
        );
        for kind in HardKind::ALL {
            for (k, l) in hard_legs(kind, a.hard_per_kind, a.seed, &ac)
                .into_iter()
                .enumerate()
            {
                out.push(seeded_leg(kind.name(), k, l.from, l.to, l.obstacles));
            }
        }
        return out;
    }
    if a.legs != "random" {
        out.extend(article_legs().into_iter().map(|s| named_leg(s, "paper")));
    }
    if a.legs != "article" {
        for class in LegClass::ALL {
            for (k, l) in random_legs(class, a.per_class, a.seed, &ac)
                .into_iter()
                .enumerate()
            {
                out.push(seeded_leg(class.name(), k, l.from, l.to, l.obstacles));
            }
        }
    }
    out
}

fn problem(leg: &Leg, s: &Start, margin_m: f64) -> AircraftLeg {
    AircraftLeg {
        aircraft: leg.spec.aircraft,
        start: s.start,
        end: s.end,
        obstacles: s.domes.clone(),
        margin_m,
    }
}

fn aircraft_json(ac: &Aircraft) -> Value {
    json!({
        "mass_kg": ac.mass_kg, "wing_area_m2": ac.wing_area_m2, "gravity_mps2": ac.gravity_mps2,
        "cl0": ac.cl0, "cl_alpha": ac.cl_alpha, "cd0": ac.cd0, "k_induced": ac.k_induced,
        "thrust_max_n": ac.thrust_max_n,
    })
}

fn bound_json(lo: f64, hi: f64) -> Value {
    let f = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    json!([f(lo), f(hi)])
}

/// The legs file casadi_legs.py reads.
fn legs_json(legs: &[Leg], a: &Args, margin_m: f64) -> Value {
    let legs: Vec<Value> = legs
        .iter()
        .map(|l| {
            let p = problem(l, &l.starts[0], margin_m);
            json!({
                "name": l.name,
                "class": l.class,
                "aircraft": aircraft_json(&l.spec.aircraft),
                "margin_m": margin_m,
                "state_bounds": p.state_bounds().iter().map(|b| bound_json(b.lo, b.hi)).collect::<Vec<_>>(),
                "control_bounds": p.control_bounds().iter().map(|b| bound_json(b.lo, b.hi)).collect::<Vec<_>>(),
                "tf_bound": bound_json(p.tf_bound().lo, p.tf_bound().hi),
                "guesses": l.starts.iter().map(|s| json!({
                    "start": state_vector(&s.start),
                    "end": state_vector(&s.end),
                    "domes": s.domes.iter().map(|o| json!({
                        "x_m": o.x_m, "y_m": o.y_m, "z_m": o.z_m, "radius_m": o.radius_m,
                    })).collect::<Vec<_>>(),
                    "t_s": s.guess.t_s,
                    "states": s.guess.states,
                    "controls": s.guess.controls.clone().unwrap_or_else(|| vec![[0.0, 0.0, 0.5]; s.guess.t_s.len()]),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "settings": { "n": a.n, "rk4_steps": a.rk4_steps, "constr_tol": a.constr_tol },
        "legs": legs,
    })
}

/// Runs casadi_legs.py over the legs; after a crash of the process it starts again after
/// the last leg written, that leg marked as lost. Returns one result row per leg (None
/// where none came back) and the seconds the Python side took.
fn run_python(
    py: &Path,
    legs_file: &Path,
    results_file: &Path,
    build: &Path,
    n_legs: usize,
) -> (Vec<Option<Value>>, f64) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("peer/casadi_legs.py");
    let _ = std::fs::remove_file(results_file);
    let t0 = Instant::now();
    let mut rows: Vec<Option<Value>> = vec![None; n_legs];
    let mut next = 0;
    let mut attempts = 0;
    while next < n_legs && attempts <= n_legs {
        attempts += 1;
        let status = Command::new(py)
            .arg(&script)
            .arg("--legs")
            .arg(legs_file)
            .arg("--out")
            .arg(results_file)
            .arg("--build")
            .arg(build)
            .arg("--start")
            .arg(next.to_string())
            // FATROP's CasADi interface writes a file into the working directory.
            .current_dir(build)
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit())
            .status();
        let text = std::fs::read_to_string(results_file).unwrap_or_default();
        for line in text.lines() {
            if let Ok(v) = serde_json::from_str::<Value>(line)
                && let Some(i) = v["index"].as_u64().map(|i| i as usize)
                && i < n_legs
            {
                rows[i] = Some(v);
            }
        }
        next = rows.iter().rposition(|r| r.is_some()).map_or(0, |i| i + 1);
        match status {
            Ok(s) if s.success() => break,
            other => {
                eprintln!("peer: casadi_legs.py ended with {other:?}; leg {next} lost");
                if next < n_legs {
                    rows[next] = Some(
                        json!({ "index": next, "error": format!("python process ended: {other:?}") }),
                    );
                    next += 1;
                }
            }
        }
    }
    (rows, t0.elapsed().as_secs_f64())
}

/// One CasADi solver's result on a leg: the better of its starts (converged first, then
/// shorter t_f), times and iterations summed over the starts, and our flown check of it.
struct Theirs {
    ms: Option<f64>,
    iterations: i64,
    hessians: i64,
    success: bool,
    status: String,
    t_f: Option<f64>,
    nodes_ok: bool,
    flyable: Option<bool>,
    failures: Vec<String>,
    end_error_m: Option<f64>,
}

fn theirs(leg: &Leg, row: Option<&Value>, solver: &str, margin_m: f64) -> Theirs {
    let mut t = Theirs {
        ms: None,
        iterations: 0,
        hessians: 0,
        success: false,
        status: "missing".into(),
        t_f: None,
        nodes_ok: false,
        flyable: None,
        failures: vec![],
        end_error_m: None,
    };
    let Some(row) = row else { return t };
    if let Some(e) = row["error"].as_str() {
        t.status = format!("error: {e}");
        return t;
    }
    let Some(guesses) = row["guesses"].as_array() else {
        return t;
    };
    let mut best: Option<(usize, &Value)> = None;
    let mut ms = 0.0;
    let mut any_ms = false;
    for (gi, g) in guesses.iter().enumerate() {
        let r = &g[solver];
        if let Some(m) = r["ms"].as_f64() {
            ms += m;
            any_ms = true;
        }
        t.iterations += r["iterations"].as_i64().unwrap_or(0);
        t.hessians += r["hessians"].as_i64().unwrap_or(0);
        let key = |r: &Value| {
            (
                !r["success"].as_bool().unwrap_or(false),
                r["t_f"].as_f64().unwrap_or(f64::INFINITY),
            )
        };
        if best.is_none_or(|(_, b)| key(r) < key(b)) {
            best = Some((gi, r));
        }
    }
    t.ms = any_ms.then_some(ms);
    let Some((gi, r)) = best else { return t };
    t.success = r["success"].as_bool().unwrap_or(false);
    t.status = r["status"].as_str().unwrap_or("?").to_string();
    if let Some(e) = r["error"].as_str() {
        t.status = format!("{}: {e}", t.status);
    }
    t.t_f = r["t_f"].as_f64();
    t.nodes_ok = r["nodes_ok"].as_bool().unwrap_or(false);
    if let (Some(tf), Some(a0), Some(u)) = (t.t_f, r["alpha0"].as_f64(), r["controls"].as_array()) {
        let s = &leg.starts[gi];
        let p = problem(leg, s, margin_m);
        let n = u.len();
        let mut us: Vec<Vec<f64>> = u
            .iter()
            .map(|c| {
                c.as_array()
                    .map(|c| c.iter().filter_map(Value::as_f64).collect())
                    .unwrap_or_default()
            })
            .collect();
        if n > 0 && tf.is_finite() && tf > 0.0 && us.iter().all(|c| c.len() == 3) {
            us.push(us[n - 1].clone());
            let t_s: Vec<f64> = (0..=n)
                .map(|k| if k == n { tf } else { tf * k as f64 / n as f64 })
                .collect();
            let mut x0 = state_vector(&s.start).to_vec();
            x0[uavmp_gpm::aircraft_leg::ALPHA] = a0;
            let v = verify_flight(
                &p,
                ControlHistory { t_s, u: us },
                &x0,
                &leg.spec.obstacles,
                &IntegrationSettings::default(),
            );
            t.flyable = Some(v.flyable());
            t.end_error_m = Some(v.end_position_error_m);
            t.failures = v.failures;
        }
    }
    t
}

#[derive(Clone)]
struct Ours {
    /// Timed on both sides of the CasADi run (`ms`).
    before_ms: f64,
    after_ms: f64,
    t_f: f64,
    /// Converged and flyable (`LegSolution::is_converged`).
    converged: bool,
    status: String,
    reason: Option<String>,
    qps: usize,
}

impl Ours {
    /// The mean of the two timings, so that a linear drift of the machine's speed cancels in
    /// the ratio.
    fn ms(&self) -> f64 {
        0.5 * (self.before_ms + self.after_ms)
    }
}

struct Record {
    article: bool,
    ours: Ours,
    theirs: Vec<Theirs>,
    ratio: Option<f64>,
    diff: Option<f64>,
}

/// Medians and ranges of one group of legs: each solver's times over the legs it solved,
/// the ratio and the t_f difference over the legs both ours and FATROP-cg solved.
fn summarize(name: &str, rs: &[&Record]) {
    println!(
        "
{name} ({}):",
        rs.len()
    );
    let names = ["FATROP-cg", "IPOPT-cg", "IPOPT"];
    let line = |label: &str, mut v: Vec<f64>, solved: usize, extra: String| {
        let r = range(&v);
        println!(
            "  {label:<10} solved {solved:>2}/{}{extra}; median {} ms, range {}",
            rs.len(),
            opt(median(&mut v), 0),
            r.map_or("-".into(), |(a, b)| format!("{a:.0}–{b:.0} ms")),
        );
    };
    let conv: Vec<f64> = rs
        .iter()
        .filter(|r| r.ours.converged)
        .map(|r| r.ours.ms())
        .collect();
    let n = conv.len();
    line("ours", conv, n, " converged & flyable".into());
    let side = |f: fn(&Ours) -> f64| -> Vec<f64> {
        rs.iter()
            .filter(|r| r.ours.converged)
            .map(|r| f(&r.ours))
            .collect()
    };
    println!(
        "  {:<10} (the mean of two timings: median {} ms before the CasADi side, {} ms after)",
        "",
        opt(median(&mut side(|o| o.before_ms)), 0),
        opt(median(&mut side(|o| o.after_ms)), 0)
    );
    for (k, label) in names.iter().enumerate() {
        let solved: Vec<&Theirs> = rs
            .iter()
            .map(|r| &r.theirs[k])
            .filter(|t| t.success)
            .collect();
        let fly = solved.iter().filter(|t| t.flyable == Some(true)).count();
        let nodes = solved.iter().filter(|t| t.nodes_ok).count();
        line(
            label,
            solved.iter().filter_map(|t| t.ms).collect(),
            solved.len(),
            format!(" ({nodes} within bounds at the nodes, {fly} flyable by our check)"),
        );
    }
    let mut ratios: Vec<f64> = rs.iter().filter_map(|r| r.ratio).collect();
    let rr = range(&ratios);
    println!(
        "  ratio ours/FATROP-cg over {} legs: median {}, range {}",
        ratios.len(),
        opt(median(&mut ratios), 2),
        rr.map_or("-".into(), |(a, b)| format!("{a:.2}–{b:.2}"))
    );
    let diffs: Vec<f64> = rs.iter().filter_map(|r| r.diff).collect();
    let agree = diffs.iter().filter(|d| d.abs() <= 100.0 * TF_AGREE).count();
    let dr = range(&diffs);
    println!(
        "  t_f (ours − FATROP-cg)/FATROP-cg within ±{:.2} %: {agree} of {} legs; range {}",
        100.0 * TF_AGREE,
        diffs.len(),
        dr.map_or("-".into(), |(a, b)| format!("{a:+.3} … {b:+.3} %"))
    );
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn range(v: &[f64]) -> Option<(f64, f64)> {
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    lo.is_finite().then_some((lo, hi))
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// A short status: `ok/flyable` (solved, and flyable by our check), `ok/not_flyable`, or
/// why it was not solved.
fn their_label(t: &Theirs) -> String {
    if !t.success {
        let s = &t.status;
        return if s.contains("Infeasible") {
            "infeasible".into()
        } else if s.contains("Iterations") {
            "iteration_limit".into()
        } else if let Some(f) = s.strip_prefix("flag_") {
            format!("failed (flag {})", f.split('_').next().unwrap_or("?"))
        } else {
            s.chars().take(17).collect()
        };
    }
    match t.flyable {
        Some(true) => "ok/flyable".into(),
        Some(false) => "ok/not_flyable".into(),
        None => "ok".into(),
    }
}

fn main() {
    let a = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("peer: {e}");
            std::process::exit(2);
        }
    };
    let target = target_dir();
    let work = target.join("tmp").join("peer");
    let build = work.join("build");
    if let Err(e) = std::fs::create_dir_all(&build) {
        skip(&format!("cannot create {}: {e}", build.display()));
    }
    let py = match ensure_venv(&target, &build) {
        Ok(p) => p,
        Err(e) => skip(&e),
    };
    let out_csv = a.out.clone().unwrap_or_else(|| work.join("peer.csv"));
    let run_t0 = Instant::now();
    let opts = LegOptions::default();
    let margin = opts.obstacle_margin_m;
    let mut legs = legs_of(&a);
    eprintln!(
        "peer: {} legs ({}, from {}), ours, then casadi {CASADI_VERSION} (N = {}, {} RK4 step(s)), then ours again",
        legs.len(),
        a.legs,
        a.guess.to_uppercase(),
        a.n,
        a.rk4_steps
    );

    // Ours, one leg at a time, nothing else running.
    let mut ours = Vec::new();
    let from_si = |l: &Leg| {
        solve_leg_si(
            &l.spec.aircraft,
            &l.spec.start,
            &l.spec.end,
            &l.spec.obstacles,
            &opts,
        )
    };
    // Ours on a leg, and with `--guess ci` the guess it started from (CasADi starts there).
    let solve_ours = |l: &Leg| {
        if a.guess != "ci" {
            return (from_si(l), None);
        }
        // As `uavmp plan` solves a leg.
        match solve_leg_from(
            GuessKind::Ci,
            &l.spec.start,
            &l.spec.end,
            &l.spec.obstacles,
            &l.spec.aircraft,
            None,
            &opts,
        ) {
            Ok(run) => {
                let guess = uavmp_gpm::InitialGuess {
                    t_s: run.guess.t_s.clone(),
                    states: run.guess.states.clone(),
                    controls: None,
                };
                (run.solution, Some(guess))
            }
            Err(e) => {
                eprintln!(
                    "peer: {} has no CBC path ({}); from SI instead",
                    l.name, e.reason
                );
                (from_si(l), None)
            }
        }
    };
    for l in &mut legs {
        let t0 = Instant::now();
        let (s, guess) = solve_ours(l);
        if let Some(g) = guess {
            l.starts = vec![start_of(&l.spec, g)];
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let (status, reason) = s.status();
        eprintln!(
            "peer: ours {:<22} {:>7.0} ms  t_f {:.3}  {status}",
            l.name, ms, s.gpm.t_f
        );
        ours.push(Ours {
            before_ms: ms,
            after_ms: f64::NAN,
            t_f: s.gpm.t_f,
            converged: s.is_converged(),
            status: status.to_string(),
            reason,
            qps: s.gpm.stats.qps,
        });
    }
    let legs_file = work.join("legs.json");
    std::fs::write(&legs_file, legs_json(&legs, &a, margin).to_string()).expect("legs.json");
    let ours_s = run_t0.elapsed().as_secs_f64();

    let results_file = work.join("results.jsonl");
    let (rows, py_s) = run_python(&py, &legs_file, &results_file, &build, legs.len());

    // Ours again, the same solves, after the CasADi side: this VM's speed drifts by tens of
    // per cent within minutes (docs/benchmarks.md), and ours ran before theirs.
    let again_t0 = Instant::now();
    for (l, o) in legs.iter().zip(&mut ours) {
        let t0 = Instant::now();
        let t_f = solve_ours(l).0.gpm.t_f;
        o.after_ms = t0.elapsed().as_secs_f64() * 1e3;
        if (t_f - o.t_f).abs() > 1e-9 * o.t_f.abs().max(1.0) {
            eprintln!(
                "peer: ours {} gave t_f {t_f} the second time, {} the first",
                l.name, o.t_f
            );
        }
    }
    let ours_s = ours_s + again_t0.elapsed().as_secs_f64();

    // One-off costs of the CasADi side: building each solver (code generation + cc).
    println!(
        "\nCasADi {CASADI_VERSION} one-off setup (per aircraft × number of domes; not in the solve times):"
    );
    for r in rows.iter().flatten() {
        if let Some(setup) = r["setup"].as_object() {
            for v in setup.values() {
                let d = v["domes"].as_u64().unwrap_or(0);
                let part = |k: &str| {
                    let s = &v[k];
                    if s.is_null() {
                        format!("{k} unavailable")
                    } else if s["cached"].as_bool() == Some(true) {
                        format!(
                            "{k} {:.1} s (codegen {:.1} s, compiled library reused)",
                            s["setup_s"].as_f64().unwrap_or(f64::NAN),
                            s["generate_s"].as_f64().unwrap_or(f64::NAN)
                        )
                    } else if s["compile_s"].is_number() {
                        format!(
                            "{k} {:.1} s (codegen {:.1} s, cc -O3 {:.1} s, {:.1} MB of C)",
                            s["setup_s"].as_f64().unwrap_or(f64::NAN),
                            s["generate_s"].as_f64().unwrap_or(f64::NAN),
                            s["compile_s"].as_f64().unwrap_or(f64::NAN),
                            s["c_bytes"].as_f64().unwrap_or(0.0) / 1e6
                        )
                    } else {
                        format!("{k} {:.2} s", s["setup_s"].as_f64().unwrap_or(f64::NAN))
                    }
                };
                println!(
                    "  {d} dome(s): {}; {}; {}",
                    part("fatrop_cg"),
                    part("ipopt_cg"),
                    part("ipopt")
                );
            }
        }
    }

    println!(
        "\n{:<16} {:>8} {:>9} {:>9} {:>9} {:>6} {:>9} {:>9} {:>8}  {:<17} {:<17} {:<17} {:<17}",
        "leg",
        "ours ms",
        "FATcg ms",
        "IPcg ms",
        "IP ms",
        "ratio",
        "our t_f",
        "FAT t_f",
        "dt_f %",
        "ours",
        "FATROP-cg",
        "IPOPT-cg",
        "IPOPT"
    );
    let mut csv = String::from(
        "leg,class,starts,ours_ms,ours_ms_before,ours_ms_after,ours_qps,ours_t_f,ours_status,ours_converged_flyable",
    );
    for s in SOLVERS {
        for c in [
            "ms",
            "iter",
            "hessians",
            "success",
            "status",
            "t_f",
            "nodes_ok",
            "flyable",
            "end_error_m",
        ] {
            csv += &format!(",{s}_{c}");
        }
    }
    csv += ",ratio_ours_fatrop_cg,t_f_rel_diff_pct\n";
    let mut records = Vec::new();
    let mut notes = Vec::new();
    for (i, l) in legs.iter().enumerate() {
        let o = &ours[i];
        let th: Vec<Theirs> = SOLVERS
            .iter()
            .map(|s| theirs(l, rows[i].as_ref(), s, margin))
            .collect();
        let f = &th[0];
        let ratio =
            f.ms.filter(|_| f.success && o.converged)
                .map(|m| o.ms() / m);
        let diff = f
            .t_f
            .filter(|_| f.success && o.converged)
            .map(|t| 100.0 * (o.t_f - t) / t);
        let ours_label = if o.converged {
            "converged/flyable".to_string()
        } else {
            o.status.clone()
        };
        println!(
            "{:<16} {:>8.0} {:>9} {:>9} {:>9} {:>6} {:>9.3} {:>9} {:>8}  {:<17} {:<17} {:<17} {:<17}",
            l.name,
            o.ms(),
            opt(th[0].ms, 0),
            opt(th[1].ms, 0),
            opt(th[2].ms, 0),
            opt(ratio, 1),
            o.t_f,
            opt(f.t_f, 3),
            opt(diff, 3),
            ours_label,
            their_label(&th[0]),
            their_label(&th[1]),
            their_label(&th[2]),
        );
        if let Some(r) = &o.reason {
            notes.push(format!("{} ours: {r}", l.name));
        }
        for (k, t) in th.iter().enumerate() {
            if !t.success {
                notes.push(format!("{} {}: {}", l.name, SOLVERS[k], t.status));
            } else if !t.failures.is_empty() {
                notes.push(format!(
                    "{} {} (solved, not flyable): {}",
                    l.name,
                    SOLVERS[k],
                    t.failures.join("; ")
                ));
            }
        }
        csv += &format!(
            "{},{},{},{:.1},{:.1},{:.1},{},{:.6},{},{}",
            l.name,
            l.class,
            l.starts.len(),
            o.ms(),
            o.before_ms,
            o.after_ms,
            o.qps,
            o.t_f,
            o.status,
            o.converged
        );
        for t in &th {
            csv += &format!(
                ",{},{},{},{},{},{},{},{},{}",
                opt(t.ms, 1),
                t.iterations,
                t.hessians,
                t.success,
                t.status.replace(',', ";"),
                opt(t.t_f, 6),
                t.nodes_ok,
                t.flyable.map_or("".into(), |b| b.to_string()),
                opt(t.end_error_m, 3)
            );
        }
        csv += &format!(",{},{}\n", opt(ratio, 3), opt(diff, 4));
        records.push(Record {
            article: l.class == "paper",
            ours: o.clone(),
            theirs: th,
            ratio,
            diff,
        });
    }
    let groups: Vec<(&str, Vec<&Record>)> = [
        (
            "article legs",
            records.iter().filter(|r| r.article).collect::<Vec<_>>(),
        ),
        (
            if a.legs == "hard" {
                "hard legs"
            } else {
                "random legs"
            },
            records.iter().filter(|r| !r.article).collect(),
        ),
        ("all legs", records.iter().collect()),
    ]
    .into_iter()
    .filter(|(_, v)| !v.is_empty())
    .collect();
    // "all legs" only when it is more than one of the others.
    let groups = if groups.len() == 2 {
        &groups[..1]
    } else {
        &groups[..]
    };
    for (name, rs) in groups {
        summarize(name, rs);
    }
    if !notes.is_empty() {
        println!("\nnotes:");
        for n in &notes {
            println!("  {n}");
        }
    }
    println!(
        "\nours {:.0} s, casadi side {:.0} s (setup included), whole run {:.0} s",
        ours_s,
        py_s,
        run_t0.elapsed().as_secs_f64()
    );
    if let Some(d) = out_csv.parent() {
        let _ = std::fs::create_dir_all(d);
    }
    std::fs::write(&out_csv, csv).expect("peer CSV");
    println!("CSV: {}", out_csv.display());
}
