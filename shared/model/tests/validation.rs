//! Mission-file validation: the shipped article mission is valid, and every kind of bad
//! input is refused with the path of the field and the problem.

use uavmp_model::{PAPER_MISSION_JSON, PathRequest, parse_mission};

fn with(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(PAPER_MISSION_JSON).unwrap();
    edit(&mut v);
    v.to_string()
}

fn problems(text: &str) -> Vec<String> {
    match parse_mission("m.json", text) {
        Ok(_) => vec![],
        Err(e) => e.problems.iter().map(|p| p.to_string()).collect(),
    }
}

fn assert_refused(text: &str, expected: &str) {
    let p = problems(text);
    assert!(
        p.iter().any(|m| m.contains(expected)),
        "expected a problem containing {expected:?}, got {p:?}"
    );
}

#[test]
fn paper_mission_matches_the_article_tables() {
    let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
    assert_eq!(m.uavs.len(), 3);
    assert_eq!(m.targets.len(), 5);
    assert_eq!(m.obstacles.len(), 4);
    assert_eq!(m.lambda, 0.5);
    let t3 = &m.targets[2].state;
    assert_eq!(
        (t3.x_m, t3.y_m, t3.h_m, t3.speed_mps, t3.course_deg),
        (61032.0, 47372.0, 4000.0, 250.0, 27.5)
    );
    let u2 = &m.uavs[1];
    assert_eq!(
        (
            u2.entry.x_m,
            u2.entry.y_m,
            u2.entry.h_m,
            u2.entry.course_deg
        ),
        (8000.0, 12000.0, 4500.0, 90.0)
    );
    assert_eq!((u2.exit.x_m, u2.exit.y_m), (80000.0, 75000.0));
    assert_eq!(m.obstacles[0].radius_m, 5100.0);
}

#[test]
fn out_of_bound_values_name_the_field() {
    assert_refused(
        &with(|v| v["targets"][2]["state"]["speed_mps"] = 320.into()),
        "targets[2].state.speed_mps: 320 is outside [180, 300]",
    );
    assert_refused(
        &with(|v| v["uavs"][0]["entry"]["h_m"] = 12000.into()),
        "uavs[0].entry.h_m: 12000 is outside [2000, 10000]",
    );
    assert_refused(
        &with(|v| v["uavs"][1]["exit"]["pitch_deg"] = 70.into()),
        "uavs[1].exit.pitch_deg: 70 is outside [-60, 60]",
    );
    assert_refused(
        &with(|v| v["targets"][0]["state"]["roll_deg"] = (-61).into()),
        "targets[0].state.roll_deg",
    );
    assert_refused(
        &with(|v| v["lambda"] = 1.5.into()),
        "lambda: 1.5 is outside [0, 1]",
    );
    assert_refused(
        &with(|v| v["refine_rounds"] = 0.into()),
        "refine_rounds: 0 is outside 1..=20",
    );
    assert_refused(
        &with(|v| v["refine_rounds"] = 21.into()),
        "refine_rounds: 21 is outside 1..=20",
    );
    assert_refused(&with(|v| v["refine_rounds"] = (-1).into()), "refine_rounds");
    assert_refused(
        &with(|v| v["obstacles"][1]["radius_m"] = (-4).into()),
        "obstacles[1].radius_m: -4 must be positive",
    );
}

#[test]
fn non_numbers_and_overflow_are_refused() {
    // JSON has no NaN; an overflowing literal is the way a non-finite number arrives.
    let text = PAPER_MISSION_JSON.replacen("\"x_m\": 43999", "\"x_m\": 1e999", 1);
    assert!(!problems(&text).is_empty());
    assert_refused(
        &with(|v| v["targets"][0]["state"]["x_m"] = "far".into()),
        "targets[0].state.x_m",
    );
    assert_refused(
        &with(|v| v["uavs"][0]["entry"]["speed"] = 240.into()),
        "unknown field `speed`",
    );
    assert_refused(
        &with(|v| {
            v["uavs"][0]["entry"]
                .as_object_mut()
                .unwrap()
                .remove("speed_mps");
        }),
        "missing field `speed_mps`",
    );
    assert!(!problems("{not json").is_empty());
}

#[test]
fn ids_fleet_and_references() {
    assert_refused(
        &with(|v| v["targets"][3]["id"] = 1.into()),
        "targets[3].id: 1 is used already by targets[0]",
    );
    assert_refused(
        &with(|v| v["uavs"][2]["id"] = 2.into()),
        "uavs[2].id: 2 is used already by uavs[1]",
    );
    assert_refused(
        &with(|v| v["uavs"] = serde_json::json!([])),
        "uavs: the fleet is empty",
    );
    assert_refused(
        &with(|v| v["uavs"][0]["aircraft"] = "glider".into()),
        "uavs[0].aircraft: \"glider\" is not a type defined",
    );
    assert_refused(
        &with(|v| v["aircraft"] = serde_json::json!({"fast": {"speed_max_mps": 100}})),
        "aircraft.fast.speed_max_mps",
    );
}

#[test]
fn states_inside_a_keep_out_are_refused() {
    // Target 1 moved onto obstacle 0's centre at 4000 m: 4000 < 5100.
    assert_refused(
        &with(|v| {
            v["targets"][0]["state"]["x_m"] = 37000.into();
            v["targets"][0]["state"]["y_m"] = 33000.into();
        }),
        "targets[0].state: lies inside obstacles[0]",
    );
}

#[test]
fn size_limits() {
    let many = |n: usize| {
        serde_json::Value::Array(vec![
            serde_json::json!({"x_m": 0, "y_m": 0, "radius_m": 1});
            n
        ])
    };
    assert_refused(
        &with(|v| v["obstacles"] = many(257)),
        "257 obstacles, more than the limit of 256",
    );
    let big = format!("{}{}", " ".repeat(4 << 20), PAPER_MISSION_JSON);
    assert_refused(&big, "more than the limit");
    let uav = serde_json::json!({"id": 1, "entry": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 240, "course_deg": 0},
        "exit": {"x_m": 0, "y_m": 90000, "h_m": 4000, "speed_mps": 240, "course_deg": 0}});
    assert_refused(
        &with(|v| v["uavs"] = serde_json::Value::Array(vec![uav.clone(); 65])),
        "65 UAVs, more than the limit of 64",
    );
}

#[test]
fn overrides_apply_and_are_checked() {
    let text = with(|v| {
        v["aircraft"] = serde_json::json!({"small": {"r_h_m": 1500, "speed_max_mps": 280}});
        v["uavs"][0]["aircraft"] = "small".into();
    });
    let m = parse_mission("m", &text).unwrap();
    let a = m.aircraft_type("small");
    assert_eq!(a.r_h_m, 1500.0);
    assert_eq!(a.speed_max_mps, 280.0);
    assert_eq!(m.aircraft_type("default").r_h_m, 3000.0);
    assert_eq!(
        m.fleet_types(),
        vec!["small".to_string(), "default".to_string()]
    );
}

#[test]
fn angle_problems_are_reported_in_degrees() {
    assert_refused(
        &with(|v| v["aircraft"] = serde_json::json!({"a": {"roll_max_deg": -60}})),
        "aircraft.a.roll_max_deg: -60 must be positive",
    );
    assert_refused(
        &with(|v| v["aircraft"] = serde_json::json!({"a": {"alpha_rate_max_deg_s": 0}})),
        "aircraft.a.alpha_rate_max_deg_s: 0 must be positive",
    );
}

#[test]
fn path_requests_use_their_own_field_names() {
    let ok = r#"{"from": {"x_m": 0, "y_m": 0, "h_m": 4000, "speed_mps": 250, "course_deg": 0},
                 "to": {"x_m": 0, "y_m": 30000, "h_m": 4000, "speed_mps": 250, "course_deg": 0}}"#;
    assert!(PathRequest::parse("r", ok).is_ok());
    let bad = ok.replace(
        "\"h_m\": 4000, \"speed_mps\": 250, \"course_deg\": 0}}",
        "\"h_m\": 4000, \"speed_mps\": 350, \"course_deg\": 0}}",
    );
    let e = PathRequest::parse("r", &bad).unwrap_err().to_string();
    assert!(e.contains("to.speed_mps: 350 is outside [180, 300]"), "{e}");
    let bad = ok.replace("\"from\"", "\"aircraft\": {\"r_h_m\": -3}, \"from\"");
    let e = PathRequest::parse("r", &bad).unwrap_err().to_string();
    assert!(e.contains("aircraft.r_h_m"), "{e}");
}

#[test]
fn random_missions_are_valid_and_reproducible() {
    use uavmp_model::random::{RandomMissionSpec, random_mission};
    for seed in 0..20 {
        let spec = RandomMissionSpec {
            uavs: 3 + seed as usize % 5,
            targets: 10 + seed as usize,
            obstacles: 6,
            seed,
        };
        let m = random_mission(&spec);
        uavmp_model::validate::validate_mission("random", &m).unwrap();
        assert_eq!(m.targets.len(), spec.targets);
        assert_eq!(m.uavs.len(), spec.uavs);
        assert_eq!(m, random_mission(&spec));
        for (a, ta) in m.targets.iter().enumerate() {
            let nearest = m
                .targets
                .iter()
                .enumerate()
                .filter(|(b, _)| *b != a)
                .map(|(_, tb)| (ta.state.x_m - tb.state.x_m).hypot(ta.state.y_m - tb.state.y_m))
                .fold(f64::INFINITY, f64::min);
            assert!(
                (25_000.0..=45_000.0).contains(&nearest),
                "nearest target {nearest}"
            );
        }
    }
}

#[test]
fn the_json_schema_names_exactly_the_fields_the_parser_takes() {
    use std::collections::BTreeSet;
    let schema: serde_json::Value =
        serde_json::from_str(include_str!("../../../docs/mission.schema.json")).unwrap();
    let props = |v: &serde_json::Value| -> BTreeSet<String> {
        v["properties"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect()
    };
    let keys = |v: &serde_json::Value| -> BTreeSet<String> {
        v.as_object().unwrap().keys().cloned().collect()
    };
    // A mission with every optional field present, overrides included.
    let mut m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
    let all: serde_json::Value = serde_json::json!({
        "mass_kg": 1, "wing_area_m2": 1, "cl0": 0.2, "cl_alpha_per_rad": 4.5, "cd0": 0.02, "k_induced": 0.1,
        "thrust_max_n": 5000, "h_min_m": 2000, "h_max_m": 10000, "speed_min_mps": 180, "speed_max_mps": 300,
        "pitch_max_deg": 60, "roll_max_deg": 60, "alpha_min_deg": -6, "alpha_max_deg": 12,
        "alpha_rate_max_deg_s": 6, "roll_rate_max_deg_s": 9, "r_h_m": 3000, "r_v_m": 4000});
    m.aircraft
        .insert("full".into(), serde_json::from_value(all).unwrap());
    m.origin = Some(serde_json::from_str(r#"{"lat_deg": 52, "lon_deg": 5}"#).unwrap());
    m.cost_model = uavmp_model::CostModel::Calibrated;
    m.refine_rounds = Some(3);
    let v = serde_json::to_value(&m).unwrap();
    assert_eq!(keys(&v), props(&schema));
    let defs = &schema["$defs"];
    assert_eq!(keys(&v["origin"]), props(&defs["origin"]));
    assert_eq!(keys(&v["uavs"][0]), props(&defs["uav"]));
    // States and domes may be written geodetically as well.
    let with = |v: &serde_json::Value, extra: &[&str]| -> BTreeSet<String> {
        let mut k = keys(v);
        k.extend(extra.iter().map(|s| s.to_string()));
        k
    };
    let geo = ["lat_deg", "lon_deg", "alt_m"];
    assert_eq!(with(&v["uavs"][0]["entry"], &geo), props(&defs["state"]));
    assert_eq!(keys(&v["targets"][0]), props(&defs["target"]));
    assert_eq!(with(&v["obstacles"][0], &geo), props(&defs["obstacle"]));
    assert_eq!(keys(&v["aircraft"]["full"]), props(&defs["aircraft"]));
}

/// A zero-length leg is refused by name: a target at a UAV's entry state, two targets at one
/// state, a UAV whose exit is its entry; the same point with another course is a leg (a
/// loop) and accepted.
#[test]
fn zero_length_legs_are_refused_and_loops_are_not() {
    assert_refused(
        &with(|v| v["targets"][2]["state"] = v["uavs"][1]["entry"].clone()),
        "targets[2].state: the same state as uavs[1].entry",
    );
    assert_refused(
        &with(|v| v["targets"][4]["state"] = v["targets"][0]["state"].clone()),
        "targets[4].state: the same state as targets[0].state",
    );
    assert_refused(
        &with(|v| v["uavs"][0]["exit"] = v["uavs"][0]["entry"].clone()),
        "uavs[0].exit: the same state as uavs[0].entry",
    );
    // 360° away is the same course; 0.3 m away the same point.
    assert_refused(
        &with(|v| {
            let mut s = v["uavs"][1]["entry"].clone();
            s["course_deg"] = (s["course_deg"].as_f64().unwrap() + 360.0).into();
            s["x_m"] = (s["x_m"].as_f64().unwrap() + 0.3).into();
            v["targets"][2]["state"] = s;
        }),
        "zero length",
    );
    for loop_leg in [
        with(|v| {
            let mut s = v["uavs"][1]["entry"].clone();
            s["course_deg"] = (s["course_deg"].as_f64().unwrap() + 90.0).into();
            v["targets"][2]["state"] = s;
        }),
        with(|v| {
            let mut s = v["uavs"][1]["entry"].clone();
            s["speed_mps"] = (s["speed_mps"].as_f64().unwrap() - 10.0).into();
            v["targets"][2]["state"] = s;
        }),
    ] {
        assert!(problems(&loop_leg).is_empty(), "{:?}", problems(&loop_leg));
    }
    // A leg request with the same state at both ends says so on `to`.
    let s = r#"{"x_m": 20000, "y_m": 20000, "h_m": 4000, "speed_mps": 250, "course_deg": 0}"#;
    let e = PathRequest::parse("leg.json", &format!(r#"{{"from": {s}, "to": {s}}}"#))
        .expect_err("a zero-length leg is refused");
    assert!(
        e.problems
            .iter()
            .any(|p| p.to_string().contains("to: the same state as from")),
        "{e}"
    );
}
