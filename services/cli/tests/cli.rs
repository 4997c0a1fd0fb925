//! The `uavmp` binary as a user runs it: outputs parse and compose (edges → PROBLEM →
//! assign), bad input exits with code 2 and names the field, a leg and the whole article
//! mission are planned.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn uavmp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uavmp"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn paper() -> String {
    root()
        .join("missions/paper-3uav-5tgt.json")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uavmp-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn json_of(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

fn assert_refused(o: &Output, expected: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains(expected), "expected {expected:?} in {err}");
}

#[test]
fn edges_of_the_article_mission() {
    let v = json_of(&uavmp(&["edges", &paper()]));
    assert_eq!(v["mission"], "paper-3uav-5tgt");
    let edges = v["edges"].as_array().unwrap();
    assert_eq!(edges.len(), 53);
    for e in edges {
        assert_eq!(e["feasible"], true);
        let s = e["samples"].as_array().unwrap();
        let p = |k: usize| -> Vec<f64> {
            s[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        for k in 1..s.len() {
            let (a, b) = (p(k - 1), p(k));
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            assert!(d <= 100.0 + 1e-6, "samples {d} m apart");
        }
        let cost = e["cost_s"].as_f64().unwrap();
        let len = e["length_m"].as_f64().unwrap();
        assert!(cost > 0.0 && len > 0.0);
        assert!(e["horizontal_word"].as_str().unwrap().len() == 3);
    }
    assert!(edges.iter().any(|e| e["avoids_obstacles"] == true));
    // The first sample is the entry of UAV 1.
    let first = &edges[0];
    assert_eq!(first["from"], "entry:1");
    assert_eq!(first["samples"][0][0].as_f64().unwrap(), 10000.0);
}

#[test]
fn edges_problem_feeds_assign() {
    let o = uavmp(&["edges", &paper(), "--problem"]);
    let problem = json_of(&o);
    assert_eq!(problem["targets"].as_array().unwrap().len(), 5);
    let file = tmp("problem.json");
    std::fs::write(&file, serde_json::to_string(&problem).unwrap()).unwrap();
    let a = json_of(&uavmp(&["assign", file.to_str().unwrap()]));
    let mut visited: Vec<i64> = a["routes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| {
            r["targets"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t.as_i64().unwrap())
        })
        .collect();
    visited.sort();
    assert_eq!(visited, vec![1, 2, 3, 4, 5]);
    assert_eq!(a["proven_optimal"], true);
    // F recomputed from the routes and the PROBLEM's own costs.
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for r in a["routes"].as_array().unwrap() {
        let u = problem["uavs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|u| u["id"] == r["uav"])
            .unwrap();
        let ts: Vec<usize> = r["targets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_u64().unwrap() as usize - 1)
            .collect();
        let c = if ts.is_empty() {
            u["entry_to_exit"].as_f64().unwrap()
        } else {
            let mut c = u["entry_to_target"][ts[0]].as_f64().unwrap();
            for w in ts.windows(2) {
                c += u["target_to_target"][w[0]][w[1]].as_f64().unwrap();
            }
            c + u["target_to_exit"][*ts.last().unwrap()].as_f64().unwrap()
        };
        assert!((c - r["cost"].as_f64().unwrap()).abs() < 1e-9);
        sum += c;
        max = max.max(c);
    }
    assert!((0.5 * sum + 0.5 * max - a["objective"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn bad_input_is_refused_with_the_field_named() {
    let text = std::fs::read_to_string(paper()).unwrap().replacen(
        "\"speed_mps\": 250",
        "\"speed_mps\": 320",
        1,
    );
    let f = tmp("bad-mission.json");
    std::fs::write(&f, text).unwrap();
    assert_refused(
        &uavmp(&["edges", f.to_str().unwrap()]),
        "targets[0].state.speed_mps: 320 is outside [180, 300]",
    );
    assert_refused(
        &uavmp(&["plan", f.to_str().unwrap()]),
        "targets[0].state.speed_mps",
    );
    assert_refused(
        &uavmp(&["edges", "/nonexistent/mission.json"]),
        "cannot read",
    );
    let f = tmp("bad-problem.json");
    std::fs::write(&f, r#"{"lambda": 1.5, "targets": [1], "uavs": []}"#).unwrap();
    assert_refused(&uavmp(&["assign", f.to_str().unwrap()]), "lambda");
    let f = tmp("bad-path.json");
    std::fs::write(&f, r#"{"from": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 250, "course_deg": 0}, "to": {"x_m": 0, "y_m": "north", "h_m": 4000, "speed_mps": 250, "course_deg": 0}}"#).unwrap();
    assert_refused(&uavmp(&["path", f.to_str().unwrap()]), "to.y_m");
    let f = tmp("bad-leg.json");
    std::fs::write(&f, r#"{"from": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 250, "course_deg": 0}, "to": {"x_m": 0, "y_m": 30000, "h_m": 4000, "speed_mps": 250, "course_deg": 0}, "initial_guess": "xi", "nodes": 200}"#).unwrap();
    let o = uavmp(&["leg", f.to_str().unwrap()]);
    assert_refused(&o, "initial_guess: \"xi\" is not one of");
    assert_refused(&o, "nodes: 200 LG points per interval is outside [3, 30]");
    assert_refused(
        &uavmp(&["plan", "--guess", "zz", "--out", tmp("o").to_str().unwrap()]),
        "zz",
    );
    // Options of the stack's clients are checked before any connection is tried.
    assert_refused(
        &uavmp(&["status", "m1", "--timeout-s", "nan"]),
        "not a number of seconds",
    );
    assert_refused(
        &uavmp(&["status", "m1", "--timeout-s", "1e20"]),
        "at most a week",
    );
    assert_refused(
        &uavmp(&["submit", paper().as_str(), "--out", "x"]),
        "--wait",
    );
}

#[test]
fn a_path_request_flies_round_a_dome() {
    let f = tmp("path.json");
    std::fs::write(
        &f,
        r#"{"from": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 250, "course_deg": 0},
        "to": {"x_m": 0, "y_m": 40000, "h_m": 4000, "speed_mps": 250, "course_deg": 0},
        "obstacles": [{"x_m": 300, "y_m": 20000, "radius_m": 5000}]}"#,
    )
    .unwrap();
    let e = json_of(&uavmp(&["path", f.to_str().unwrap()]));
    assert_eq!(e["avoids_obstacles"], true);
    assert!(e["length_m"].as_f64().unwrap() > 40000.0);
    for s in e["samples"].as_array().unwrap() {
        let (x, y, h) = (
            s[0].as_f64().unwrap(),
            s[1].as_f64().unwrap(),
            s[2].as_f64().unwrap(),
        );
        assert!(((x - 300.0).powi(2) + (y - 20000.0).powi(2) + h * h).sqrt() >= 5000.0);
    }
}

#[test]
fn a_leg_is_solved_and_verified() {
    let f = tmp("leg.json");
    std::fs::write(&f, r#"{"from": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 240, "course_deg": 0},
        "to": {"x_m": 6000, "y_m": 30000, "h_m": 4000, "speed_mps": 250, "course_deg": 20}, "initial_guess": "ci"}"#).unwrap();
    let v = json_of(&uavmp(&["leg", f.to_str().unwrap()]));
    assert_eq!(v["status"], "converged", "{v}");
    let tf = v["t_f_s"].as_f64().unwrap();
    // Faster than at the boundary speeds, slower than at V_max all the way.
    let dist = (6000f64.powi(2) + 30000f64.powi(2)).sqrt();
    assert!(tf > dist / 300.0 && tf < dist / 240.0, "t_f {tf}");
    assert_eq!(v["state_names"].as_array().unwrap().len(), 8);
    assert_eq!(v["control_names"].as_array().unwrap().len(), 3);
    let t: Vec<f64> = v["samples"]["t_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(t[0], 0.0);
    assert!((t.last().unwrap() - tf).abs() < 1e-9);
    assert!(t.windows(2).all(|w| w[1] - w[0] <= 1.0 + 1e-9));
    assert!(
        v["verification"]["final_position_error_m"]
            .as_f64()
            .unwrap()
            < 12.0
    );
    assert_eq!(v["samples"]["state"][0][3].as_f64().unwrap().round(), 240.0);
    assert_eq!(v["verification"]["flyable"], true, "{v}");
    assert_eq!(v["control_history"]["interpolation"], "previous");
}

#[test]
fn a_leg_that_does_not_converge_exits_3_unless_partial_results_are_allowed() {
    // A zero-length leg (the same state at both ends) is refused by validation, naming `to`.
    let f = tmp("zero-leg.json");
    let s = r#"{"x_m": 20000, "y_m": 20000, "h_m": 4000, "speed_mps": 250, "course_deg": 0}"#;
    std::fs::write(&f, format!(r#"{{"from": {s}, "to": {s}}}"#)).unwrap();
    let o = uavmp(&["leg", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("to: the same state as from"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A leg no aircraft of this type can fly: a 4000-m climb at constant speed with 10 N of
    // thrust (the energy is not there), so no solver can converge on it.
    let f = tmp("impossible-leg.json");
    let from = r#"{"x_m": 0, "y_m": 0, "h_m": 2000, "speed_mps": 250, "course_deg": 0}"#;
    let to = r#"{"x_m": 0, "y_m": 20000, "h_m": 6000, "speed_mps": 250, "course_deg": 0}"#;
    std::fs::write(
        &f,
        format!(r#"{{"from": {from}, "to": {to}, "aircraft": {{"thrust_max_n": 10}}}}"#),
    )
    .unwrap();
    let o = uavmp(&["leg", f.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: Value = serde_json::from_slice(&o.stdout).expect("the leg is printed all the same");
    assert_ne!(v["status"], "converged");
    assert!(v["reason"].as_str().is_some_and(|r| !r.is_empty()), "{v}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--allow-partial"));
    let o = uavmp(&["leg", f.to_str().unwrap(), "--allow-partial"]);
    assert_eq!(o.status.code(), Some(0));
}

#[test]
fn the_article_mission_is_planned_end_to_end() {
    let out = tmp("plan-out");
    let o = uavmp(&["plan", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("the article's Table 4"), "{stdout}");
    // Every leg row of the table has a value under each of its 13 column headings.
    let rows: Vec<&str> = stdout.lines().filter(|l| l.contains("converged")).collect();
    assert_eq!(rows.len(), 8, "{stdout}");
    for row in rows {
        // "→" splits the leg name into three words: 13 columns, 15 fields.
        assert_eq!(row.split_whitespace().count(), 15, "{row}");
    }
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    let ours = r["assignment"]["objective"].as_f64().unwrap();
    let theirs = r["article_assignment"]["objective"].as_f64().unwrap();
    assert!(
        ours <= theirs + 1e-9,
        "our F {ours} is worse than the article's {theirs}"
    );
    let legs = r["legs"].as_array().unwrap();
    // 3 UAVs with 5 targets: 5 + 3 legs.
    assert_eq!(legs.len(), 8);
    for l in legs {
        let t = &l["trajectory"];
        assert_eq!(t["status"], "converged", "{} → {}", l["from"], l["to"]);
        let csv =
            std::fs::read_to_string(out.join(format!("leg-uav{}-{}.csv", l["uav"], l["index"])))
                .unwrap();
        assert!(csv.starts_with("t_s,x_m,y_m,h_m,speed_mps"));
        assert_eq!(
            csv.lines().count(),
            t["samples"]["t_s"].as_array().unwrap().len() + 1
        );
        // The optimum is never slower than the CBC estimate flown at the boundary speeds.
        assert!(t["t_f_s"].as_f64().unwrap() < l["estimate_s"].as_f64().unwrap());
    }
    assert_eq!(r["all_legs_converged"], true);
}
