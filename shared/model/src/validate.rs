//! Reading and validating mission files: every problem is reported with the path of the
//! field it concerns (`targets[2].state.speed_mps: 320 is outside [180, 300]`), never a panic.

use crate::aircraft::{Aircraft, aircraft_problems};
use crate::mission::{DEFAULT_AIRCRAFT, Mission, Obstacle, State};
use serde::de::DeserializeOwned;
use std::fmt;
use std::path::Path;

pub const MAX_FILE_BYTES: u64 = 4 << 20;
pub const MAX_UAVS: usize = 64;
pub const MAX_TARGETS: usize = 512;
pub const MAX_OBSTACLES: usize = 256;
/// Most rounds of the closed loop a mission may ask for (`refine_rounds`).
pub const MAX_REFINE_ROUNDS: u32 = 20;

/// One problem found in an input, with the path of the field it concerns.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub path: String,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

/// Why an input was refused: all the problems found, in file order.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct InputError {
    pub source_name: String,
    pub problems: Vec<Problem>,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.problems.len();
        write!(
            f,
            "{}: {} problem{}",
            self.source_name,
            n,
            if n == 1 { "" } else { "s" }
        )?;
        for p in &self.problems {
            write!(f, "\n  {p}")?;
        }
        Ok(())
    }
}

impl Problem {
    pub fn at(path: impl Into<String>, message: impl Into<String>) -> Self {
        Problem {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl InputError {
    pub fn single(source_name: &str, path: &str, message: impl Into<String>) -> Self {
        InputError {
            source_name: source_name.to_string(),
            problems: vec![Problem {
                path: path.to_string(),
                message: message.into(),
            }],
        }
    }
}

/// Reads a JSON file of at most [`MAX_FILE_BYTES`] into `T`, naming the field of any type error.
pub fn read_json_file<T: DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let text = read_text_file(path)?;
    parse_json(&path.display().to_string(), &text)
}

/// Parses JSON text into `T`; an error names the field path and the problem.
pub fn parse_json<T: DeserializeOwned>(source_name: &str, text: &str) -> Result<T, InputError> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(InputError::single(
            source_name,
            "",
            format!(
                "input is {} bytes, more than the limit of {MAX_FILE_BYTES} (4 MiB)",
                text.len()
            ),
        ));
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let path = if path == "." { String::new() } else { path };
        InputError::single(source_name, &path, inner.to_string())
    })
}

/// Reads and validates a mission file.
pub fn load_mission(path: &Path) -> Result<Mission, InputError> {
    let name = path.display().to_string();
    let text = read_text_file(path)?;
    parse_mission(&name, &text)
}

/// Reads a text file of at most [`MAX_FILE_BYTES`].
pub fn read_text_file(path: &Path) -> Result<String, InputError> {
    let name = path.display().to_string();
    let meta = std::fs::metadata(path)
        .map_err(|e| InputError::single(&name, "", format!("cannot read: {e}")))?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(InputError::single(
            &name,
            "",
            format!(
                "file is {} bytes, more than the limit of {} (4 MiB)",
                meta.len(),
                MAX_FILE_BYTES
            ),
        ));
    }
    std::fs::read_to_string(path)
        .map_err(|e| InputError::single(&name, "", format!("cannot read: {e}")))
}

/// Parses and validates mission JSON text; geodetic positions (an `origin` and
/// `lat_deg`/`lon_deg`/`alt_m` fields) are turned into the mission's plane first.
pub fn parse_mission(source_name: &str, text: &str) -> Result<Mission, InputError> {
    let mut doc: serde_json::Value = parse_json(source_name, text)?;
    let is_geodetic = doc.get("origin").is_some() || mentions_geodetic(&doc);
    let (mission, converted): (Mission, Vec<String>) = if is_geodetic {
        let converted = crate::geodetic::resolve(&mut doc).map_err(|problems| InputError {
            source_name: source_name.to_string(),
            problems,
        })?;
        let m = serde_path_to_error::deserialize(doc).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." { String::new() } else { path };
            InputError::single(source_name, &path, e.into_inner().to_string())
        })?;
        (m, converted)
    } else {
        (parse_json(source_name, text)?, Vec::new())
    };
    validate_mission(source_name, &mission).map_err(|mut e| {
        // Name the fields the user wrote: a geodetic state's h is its alt_m.
        for p in &mut e.problems {
            for c in &converted {
                if let Some(field) = p.path.strip_prefix(c.as_str())
                    && (field == ".h_m" || field == ".z_m")
                {
                    p.path = format!("{c}.alt_m");
                    p.message = format!("{} (altitude above mean sea level)", p.message);
                }
            }
        }
        e
    })?;
    Ok(mission)
}

/// Whether any state or dome of mission JSON has a geodetic field.
fn mentions_geodetic(doc: &serde_json::Value) -> bool {
    let geo = |v: &serde_json::Value| {
        ["lat_deg", "lon_deg", "alt_m"]
            .iter()
            .any(|k| v.get(k).is_some())
    };
    let list = |k: &str| {
        doc.get(k)
            .and_then(|v| v.as_array())
            .cloned()
            .unwrap_or_default()
    };
    list("uavs")
        .iter()
        .any(|u| u.get("entry").is_some_and(geo) || u.get("exit").is_some_and(geo))
        || list("targets")
            .iter()
            .any(|t| t.get("state").is_some_and(geo))
        || list("obstacles").iter().any(geo)
}

struct Collector {
    problems: Vec<Problem>,
}

impl Collector {
    fn push(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem {
            path: path.into(),
            message: message.into(),
        });
    }

    fn finite(&mut self, path: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.push(path, format!("{v} is not a finite number"));
            false
        }
    }

    fn within(&mut self, path: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(path, v) && !(lo..=hi).contains(&v) {
            self.push(
                path,
                format!(
                    "{} is outside [{}, {}]",
                    fmt_num(v),
                    fmt_num(lo),
                    fmt_num(hi)
                ),
            );
        }
    }
}

fn fmt_num(v: f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    format!("{r}")
}

/// Checks a state against an aircraft's bounds and the obstacles.
fn check_state(c: &mut Collector, path: &str, s: &State, a: &Aircraft, obstacles: &[Obstacle]) {
    c.within(&format!("{path}.x_m"), s.x_m, -1e7, 1e7);
    c.within(&format!("{path}.y_m"), s.y_m, -1e7, 1e7);
    c.within(&format!("{path}.h_m"), s.h_m, a.h_min_m, a.h_max_m);
    c.within(
        &format!("{path}.speed_mps"),
        s.speed_mps,
        a.speed_min_mps,
        a.speed_max_mps,
    );
    c.finite(&format!("{path}.course_deg"), s.course_deg);
    let pmax = a.pitch_max_rad.to_degrees();
    c.within(&format!("{path}.pitch_deg"), s.pitch_deg, -pmax, pmax);
    let rmax = a.roll_max_rad.to_degrees();
    c.within(&format!("{path}.roll_deg"), s.roll_deg, -rmax, rmax);
    let p = [s.x_m, s.y_m, s.h_m];
    if p.iter().all(|v| v.is_finite()) {
        for (k, o) in obstacles.iter().enumerate() {
            let cl = o.clearance(p);
            if cl < 0.0 {
                c.push(
                    path,
                    format!(
                        "lies inside obstacles[{k}] ({:.1} m from its centre, radius {} m)",
                        cl + o.radius_m,
                        fmt_num(o.radius_m)
                    ),
                );
            }
        }
    }
}

/// Validates a parsed mission: bounds, finiteness, ids, references, sizes, keep-outs.
pub fn validate_mission(source_name: &str, m: &Mission) -> Result<(), InputError> {
    let mut c = Collector {
        problems: Vec::new(),
    };
    if m.name.trim().is_empty() {
        c.push("name", "must not be empty");
    }
    c.within("lambda", m.lambda, 0.0, 1.0);
    if let Some(n) = m.refine_rounds
        && !(1..=MAX_REFINE_ROUNDS).contains(&n)
    {
        c.push(
            "refine_rounds",
            format!("{n} is outside 1..={MAX_REFINE_ROUNDS}"),
        );
    }
    if let Some(o) = &m.origin {
        for (f, msg) in o.problems() {
            c.push(format!("origin.{f}"), msg);
        }
    }
    if m.uavs.is_empty() {
        c.push("uavs", "the fleet is empty: at least one UAV is needed");
    }
    if m.uavs.len() > MAX_UAVS {
        c.push(
            "uavs",
            format!("{} UAVs, more than the limit of {MAX_UAVS}", m.uavs.len()),
        );
    }
    if m.targets.len() > MAX_TARGETS {
        c.push(
            "targets",
            format!(
                "{} targets, more than the limit of {MAX_TARGETS}",
                m.targets.len()
            ),
        );
    }
    if m.obstacles.len() > MAX_OBSTACLES {
        c.push(
            "obstacles",
            format!(
                "{} obstacles, more than the limit of {MAX_OBSTACLES}",
                m.obstacles.len()
            ),
        );
    }
    for (name, o) in &m.aircraft {
        for (field, v) in o.fields() {
            c.finite(&format!("aircraft.{name}.{field}"), v);
        }
        for (field, msg) in aircraft_problems(&m.aircraft_type(name)) {
            c.push(format!("aircraft.{name}.{field}"), msg);
        }
    }
    for (k, o) in m.obstacles.iter().enumerate() {
        c.within(&format!("obstacles[{k}].x_m"), o.x_m, -1e7, 1e7);
        c.within(&format!("obstacles[{k}].y_m"), o.y_m, -1e7, 1e7);
        c.within(&format!("obstacles[{k}].z_m"), o.z_m, -1e5, 1e5);
        if c.finite(&format!("obstacles[{k}].radius_m"), o.radius_m) && o.radius_m <= 0.0 {
            c.push(
                format!("obstacles[{k}].radius_m"),
                format!("{} must be positive", fmt_num(o.radius_m)),
            );
        }
    }
    // Only well-formed obstacles take part in the keep-out checks of the states.
    let obstacles: Vec<Obstacle> = m
        .obstacles
        .iter()
        .copied()
        .filter(|o| {
            [o.x_m, o.y_m, o.z_m, o.radius_m]
                .iter()
                .all(|v| v.is_finite())
                && o.radius_m > 0.0
        })
        .collect();
    let mut seen = std::collections::BTreeMap::new();
    for (i, u) in m.uavs.iter().enumerate() {
        if let Some(first) = seen.insert(u.id, i) {
            c.push(
                format!("uavs[{i}].id"),
                format!("{} is used already by uavs[{first}]", u.id),
            );
        }
        if u.aircraft != DEFAULT_AIRCRAFT && !m.aircraft.contains_key(&u.aircraft) {
            c.push(
                format!("uavs[{i}].aircraft"),
                format!(
                    "\"{}\" is not a type defined in `aircraft` (defined: {})",
                    u.aircraft,
                    defined_types(m)
                ),
            );
            continue;
        }
        let a = m.aircraft_type(&u.aircraft);
        check_state(
            &mut c,
            &format!("uavs[{i}].entry"),
            &u.entry,
            &a,
            &obstacles,
        );
        check_state(&mut c, &format!("uavs[{i}].exit"), &u.exit, &a, &obstacles);
    }
    // A target must be within the bounds of at least one type the fleet flies: check it
    // against the loosest envelope of the fleet.
    let envelope = fleet_envelope(m);
    let mut seen = std::collections::BTreeMap::new();
    for (j, t) in m.targets.iter().enumerate() {
        if let Some(first) = seen.insert(t.id, j) {
            c.push(
                format!("targets[{j}].id"),
                format!("{} is used already by targets[{first}]", t.id),
            );
        }
        check_state(
            &mut c,
            &format!("targets[{j}].state"),
            &t.state,
            &envelope,
            &obstacles,
        );
    }
    zero_length_legs(&mut c, m);
    if c.problems.is_empty() {
        Ok(())
    } else {
        Err(InputError {
            source_name: source_name.to_string(),
            problems: c.problems,
        })
    }
}

/// Whether two states are the same boundary state: within 0.5 m of each other, and speed
/// (0.05 m/s), course, pitch and roll (0.05°) equal. A leg between them would have zero
/// length — nothing to optimise, t_f = 0 — which the GPM transcription cannot represent
/// (its time is t_f·τ). The same point with another course or speed is a leg with a loop.
pub fn same_state(a: &State, b: &State) -> bool {
    let d = ((a.x_m - b.x_m).powi(2) + (a.y_m - b.y_m).powi(2) + (a.h_m - b.h_m).powi(2)).sqrt();
    let angle = |x: f64, y: f64| {
        let r = (x - y).rem_euclid(360.0);
        r.min(360.0 - r) <= 0.05
    };
    d <= 0.5
        && (a.speed_mps - b.speed_mps).abs() <= 0.05
        && angle(a.course_deg, b.course_deg)
        && (a.pitch_deg - b.pitch_deg).abs() <= 0.05
        && (a.roll_deg - b.roll_deg).abs() <= 0.05
}

/// Refuses zero-length legs: a target at the same state as another target or as a UAV's
/// entry or exit, and a UAV whose exit is its entry (the leg it flies when it gets no
/// target), each reported on the later of the two fields.
fn zero_length_legs(c: &mut Collector, m: &Mission) {
    const WHY: &str = "a leg between them would have zero length (nothing to fly, t_f = 0); move one of them or give it another course or speed";
    for (i, u) in m.uavs.iter().enumerate() {
        if same_state(&u.entry, &u.exit) {
            c.push(
                format!("uavs[{i}].exit"),
                format!("the same state as uavs[{i}].entry: {WHY}"),
            );
        }
    }
    for (j, t) in m.targets.iter().enumerate() {
        for (k, o) in m.targets[..j].iter().enumerate() {
            if same_state(&o.state, &t.state) {
                c.push(
                    format!("targets[{j}].state"),
                    format!("the same state as targets[{k}].state: {WHY}"),
                );
            }
        }
        for (i, u) in m.uavs.iter().enumerate() {
            for (end, s) in [("entry", &u.entry), ("exit", &u.exit)] {
                if same_state(s, &t.state) {
                    c.push(
                        format!("targets[{j}].state"),
                        format!("the same state as uavs[{i}].{end}: {WHY}"),
                    );
                }
            }
        }
    }
}

fn defined_types(m: &Mission) -> String {
    let mut names: Vec<&str> = m.aircraft.keys().map(String::as_str).collect();
    if !names.contains(&DEFAULT_AIRCRAFT) {
        names.insert(0, DEFAULT_AIRCRAFT);
    }
    names.join(", ")
}

fn fleet_envelope(m: &Mission) -> Aircraft {
    let mut types = m.fleet_types();
    if types.is_empty() {
        types.push(DEFAULT_AIRCRAFT.to_string());
    }
    let mut e = m.aircraft_type(&types[0]);
    for t in &types[1..] {
        let a = m.aircraft_type(t);
        e.h_min_m = e.h_min_m.min(a.h_min_m);
        e.h_max_m = e.h_max_m.max(a.h_max_m);
        e.speed_min_mps = e.speed_min_mps.min(a.speed_min_mps);
        e.speed_max_mps = e.speed_max_mps.max(a.speed_max_mps);
        e.pitch_max_rad = e.pitch_max_rad.max(a.pitch_max_rad);
        e.roll_max_rad = e.roll_max_rad.max(a.roll_max_rad);
    }
    e
}
