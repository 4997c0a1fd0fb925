//! The CasADi side of the peer bench: its venv, the legs as JSON for
//! shared/experiments/peer/casadi_legs.py, and each solver's result checked by our flown check.

use super::*;
use std::io::{BufRead, BufReader, Write};

/// The CasADi release installed into the venv (its PyPI wheel ships the FATROP and IPOPT
/// plugins; the bench checks both before it starts).
pub(crate) const CASADI_VERSION: &str = "3.8.2";

/// The venv's python with CasADi `CASADI_VERSION` whose FATROP and IPOPT plugins solve a
/// tiny NLP; made on first use. `scratch`: the probe's working directory (FATROP's CasADi
/// interface writes a file there).
pub(crate) fn ensure_venv(target: &Path, scratch: &Path) -> Result<PathBuf, String> {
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
    venv::ensure(
        target,
        "peer-venv",
        &[&format!("casadi=={CASADI_VERSION}")],
        &probe,
        scratch,
    )
    .map_err(|e| {
        if e.contains(venv::PROBE_FAILS) {
            format!("{e}: casadi's fatrop or ipopt plugin does not solve a test NLP")
        } else {
            e
        }
    })
}

pub(crate) fn aircraft_json(ac: &Aircraft) -> Value {
    json!({
        "mass_kg": ac.mass_kg, "wing_area_m2": ac.wing_area_m2, "gravity_mps2": ac.gravity_mps2,
        "cl0": ac.cl0, "cl_alpha": ac.cl_alpha, "cd0": ac.cd0, "k_induced": ac.k_induced,
        "thrust_max_n": ac.thrust_max_n,
    })
}

pub(crate) fn bound_json(lo: f64, hi: f64) -> Value {
    let f = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    json!([f(lo), f(hi)])
}

/// The legs file casadi_legs.py reads.
pub(crate) fn legs_json(legs: &[Leg], a: &Args, margin_m: f64) -> Value {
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

/// Runs casadi_legs.py as a server (`--serve`: it builds every solver, says "ready", then
/// solves the legs whose indices it is sent) and has it solve the legs one at a time,
/// `repeat` times each, calling `ours(i)` (which times our solve of leg i, in ms) before,
/// between and after leg i's CasADi solves, so that both sides of a leg run within the same
/// few seconds of a machine whose speed drifts, never at the same time. After a crash of the
/// process (or an answer that does not come) the leg it was solving is marked as lost and the
/// process started again for the next one. Returns each leg's result rows (one per CasADi
/// solve of it that came back; else the lost leg's error row), our timings of each leg, and
/// the seconds the Python side took (its start-up and solver builds included).
pub(crate) fn run_python(
    py: &Path,
    legs_file: &Path,
    results_file: &Path,
    build: &Path,
    n_legs: usize,
    repeat: usize,
    mut ours: impl FnMut(usize) -> f64,
) -> (Vec<Vec<Value>>, Vec<Vec<f64>>, f64) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("peer/casadi_legs.py");
    let _ = std::fs::remove_file(results_file);
    let t_py = Instant::now();
    let mut lost = vec![None; n_legs];
    let mut timings: Vec<Vec<f64>> = Vec::with_capacity(n_legs);
    let mut server: Option<Server> = None;
    for i in 0..n_legs {
        if server.is_none() {
            server = Server::start(py, &script, legs_file, results_file, build);
        }
        let mut t = vec![ours(i)];
        for _ in 0..repeat {
            let answered = server.as_mut().is_some_and(|s| s.ask(i));
            if !answered {
                let status = server.take().map(Server::kill);
                eprintln!(
                    "peer: casadi_legs.py gave no answer for leg {i} ({status:?}); that leg is lost"
                );
                lost[i] = Some(
                    json!({ "index": i, "error": format!("python process ended: {status:?}") }),
                );
            }
            t.push(ours(i));
            if !answered {
                break;
            }
        }
        timings.push(t);
    }
    if let Some(s) = server {
        let _ = s.stop();
    }
    let py_s = t_py.elapsed().as_secs_f64() - timings.iter().flatten().sum::<f64>() / 1e3;
    let mut rows = vec![Vec::new(); n_legs];
    let text = std::fs::read_to_string(results_file).unwrap_or_default();
    for line in text.lines() {
        if let Ok(v) = serde_json::from_str::<Value>(line)
            && let Some(i) = v["index"].as_u64().map(|i| i as usize)
            && i < n_legs
        {
            rows[i].push(v);
        }
    }
    for (r, l) in rows.iter_mut().zip(lost) {
        if r.is_empty() {
            r.extend(l);
        }
    }
    (rows, timings, py_s)
}

/// casadi_legs.py running with `--serve`: its stdin, and its stdout's lines (the answers).
struct Server {
    child: std::process::Child,
    stdin: std::process::ChildStdin,
    answers: Lines,
}

impl Server {
    /// Started, and ready: every solver built. None when it cannot start or ends first.
    fn start(
        py: &Path,
        script: &Path,
        legs: &Path,
        results: &Path,
        build: &Path,
    ) -> Option<Server> {
        let mut child = Command::new(py)
            .arg(script)
            .arg("--legs")
            .arg(legs)
            .arg("--out")
            .arg(results)
            .arg("--build")
            .arg(build)
            .arg("--serve")
            // FATROP's CasADi interface writes a file into the working directory.
            .current_dir(build)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| eprintln!("peer: cannot start casadi_legs.py: {e}"))
            .ok()?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            return None;
        };
        let mut s = Server {
            child,
            stdin,
            answers: BufReader::new(stdout).lines(),
        };
        if s.answer_is("ready") {
            Some(s)
        } else {
            eprintln!(
                "peer: casadi_legs.py ended before it was ready ({:?})",
                s.kill()
            );
            None
        }
    }

    /// Leg i solved: its row written to the results file.
    fn ask(&mut self, i: usize) -> bool {
        writeln!(self.stdin, "{i}")
            .and_then(|_| self.stdin.flush())
            .is_ok()
            && self.answer_is(&format!("done {i}"))
    }

    fn answer_is(&mut self, want: &str) -> bool {
        matches!(self.answers.next(), Some(Ok(l)) if l == want)
    }

    /// Its stdin closed (the end of the legs, it then ends by itself); its exit status.
    fn stop(self) -> std::io::Result<std::process::ExitStatus> {
        let Server {
            mut child, stdin, ..
        } = self;
        drop(stdin);
        child.wait()
    }

    /// Ended now, whatever it was doing (it crashed or gave a wrong answer); its exit status.
    fn kill(self) -> std::io::Result<std::process::ExitStatus> {
        let Server {
            mut child, stdin, ..
        } = self;
        drop(stdin);
        let _ = child.kill();
        child.wait()
    }
}

type Lines = std::io::Lines<BufReader<std::process::ChildStdout>>;

/// One CasADi solver's result on a leg: the better of its starts (converged first, then
/// shorter t_f), times and iterations summed over the starts, and our flown check of it.
pub(crate) struct Theirs {
    pub(crate) ms: Option<f64>,
    pub(crate) iterations: i64,
    pub(crate) hessians: i64,
    pub(crate) success: bool,
    pub(crate) status: String,
    pub(crate) t_f: Option<f64>,
    pub(crate) nodes_ok: bool,
    pub(crate) flyable: Option<bool>,
    pub(crate) failures: Vec<String>,
    pub(crate) end_error_m: Option<f64>,
}

/// `rows`: the leg's rows, one per CasADi solve of it: the solution and its checks from the
/// first, the time the median over all (the solvers are deterministic: the same iterates).
pub(crate) fn theirs(leg: &Leg, rows: &[Value], solver: &str, margin_m: f64) -> Theirs {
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
    let Some(row) = rows.first() else { return t };
    if let Some(e) = row["error"].as_str() {
        t.status = format!("error: {e}");
        return t;
    }
    let Some(guesses) = row["guesses"].as_array() else {
        return t;
    };
    let mut best: Option<(usize, &Value)> = None;
    for (gi, g) in guesses.iter().enumerate() {
        let r = &g[solver];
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
    // Each solve's time for this solver, summed over its starts (those that have one).
    let mut times: Vec<f64> = rows
        .iter()
        .filter_map(|r| {
            let ms = r["guesses"]
                .as_array()?
                .iter()
                .map(|g| g[solver]["ms"].as_f64());
            ms.flatten().reduce(|a, b| a + b)
        })
        .collect();
    t.ms = median(&mut times);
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
