//! PROBLEM files: a valid one solved end to end with ids, and malformed ones whose errors
//! name the field path and the problem.

use uavmp_assign::*;

fn valid() -> serde_json::Value {
    serde_json::json!({
        "lambda": 0.5,
        "targets": [10, 20, 30],
        "uavs": [
            {"id": 1, "entry_to_target": [1.0, 2.0, 3.0], "target_to_exit": [1.0, 2.0, 3.0],
             "entry_to_exit": 0.5,
             "target_to_target": [[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]]},
            {"id": 2, "entry_to_target": [3.0, 2.0, 1.0], "target_to_exit": [3.0, 2.0, null],
             "entry_to_exit": null,
             "target_to_target": [[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, null, 0.0]]}
        ],
        "time_limit_s": 0.5,
        "seed": 7
    })
}

fn err_of(v: &serde_json::Value) -> String {
    match parse_problem(&v.to_string()) {
        Ok(_) => panic!("accepted: {v}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn valid_file_is_solved_with_ids() {
    let text = valid().to_string();
    let f = parse_problem(&text).unwrap();
    assert_eq!(f.seed, 7);
    assert_eq!(f.time_limit_s, 0.5);
    let out = solve_problem_json(&text).unwrap();
    assert!(out.proven_optimal);
    assert_eq!(out.routes.len(), 2);
    assert_eq!(out.routes[0].uav, 1);
    let mut all: Vec<i64> = out.routes.iter().flat_map(|r| r.targets.clone()).collect();
    all.sort();
    assert_eq!(all, vec![10, 20, 30]);
    // UAV 2 has no entry → exit edge, so it must take a target.
    assert!(!out.routes[1].targets.is_empty());
    let sum: f64 = out.routes.iter().map(|r| r.cost).sum();
    assert!((sum - out.sum).abs() < 1e-9);
    assert!((out.objective - (0.5 * out.sum + 0.5 * out.max)).abs() < 1e-9);
    // Round trip of the output document.
    let j = serde_json::to_string(&out).unwrap();
    let back: SolutionOutput = serde_json::from_str(&j).unwrap();
    assert_eq!(back, out);
}

#[test]
fn defaults_for_time_limit_and_seed() {
    let mut v = valid();
    v.as_object_mut().unwrap().remove("time_limit_s");
    v.as_object_mut().unwrap().remove("seed");
    let f = parse_problem(&v.to_string()).unwrap();
    assert_eq!((f.time_limit_s, f.seed), (1.0, 1));
}

#[test]
fn malformed_files_name_the_field() {
    let mut v = valid();
    v["uavs"][1]["target_to_target"][2] = serde_json::json!([1.0, 2.0]);
    assert_eq!(
        err_of(&v),
        "uavs[1].target_to_target[2]: has 2 entries, expected 3 (one per target)"
    );

    let mut v = valid();
    v["lambda"] = serde_json::json!(1.5);
    assert_eq!(err_of(&v), "lambda: 1.5 is outside [0, 1]");

    let mut v = valid();
    v["uavs"][0]["entry_to_target"][1] = serde_json::json!(-2.0);
    assert_eq!(
        err_of(&v),
        "uavs[0].entry_to_target[1]: cost -2 is negative"
    );

    let mut v = valid();
    v["targets"] = serde_json::json!([10, 20, 10]);
    assert_eq!(
        err_of(&v),
        "targets[2]: duplicate id 10 (also at targets[0])"
    );

    let mut v = valid();
    v["uavs"][1]["id"] = serde_json::json!(1);
    assert!(err_of(&v).starts_with("uavs[1].id: duplicate id 1"));

    let mut v = valid();
    v["uavs"] = serde_json::json!([]);
    assert!(err_of(&v).starts_with("uavs: the list is empty"));

    let mut v = valid();
    v["uavs"][0]["target_to_exit"] = serde_json::json!([1.0, 2.0]);
    assert_eq!(
        err_of(&v),
        "uavs[0].target_to_exit: has 2 entries, expected 3 (one per target)"
    );

    // Type errors and unknown or missing fields, with the path.
    let mut v = valid();
    v["uavs"][0]["entry_to_target"][2] = serde_json::json!("far");
    let e = err_of(&v);
    assert!(
        e.starts_with("uavs[0].entry_to_target[2]: invalid type: string"),
        "{e}"
    );

    let mut v = valid();
    v["uavs"][1]["speed"] = serde_json::json!(3);
    let e = err_of(&v);
    assert!(e.starts_with("uavs[1].speed: unknown field `speed`"), "{e}");

    let mut v = valid();
    v["uavs"][0]
        .as_object_mut()
        .unwrap()
        .remove("entry_to_exit");
    let e = err_of(&v);
    assert!(
        e.starts_with("uavs[0]: missing field `entry_to_exit`"),
        "{e}"
    );

    let mut v = valid();
    v["targets"][1] = serde_json::json!(2.5);
    let e = err_of(&v);
    assert!(e.starts_with("targets[1]: invalid type"), "{e}");

    let mut v = valid();
    v["time_limit_s"] = serde_json::json!(-1);
    assert!(err_of(&v).starts_with("time_limit_s: -1 is not"));

    // Non-finite numbers are not JSON; a huge one overflows and is named.
    let text = valid()
        .to_string()
        .replace("\"entry_to_exit\":0.5", "\"entry_to_exit\":1e999");
    let e = parse_problem(&text).unwrap_err().to_string();
    assert!(
        e.contains("entry_to_exit") || e.contains("number out of range"),
        "{e}"
    );

    assert!(parse_problem("").is_err());
    assert!(parse_problem("[1, 2]").is_err());
    assert!(parse_problem("{\"lambda\": 0.5").is_err());
}

#[test]
fn infeasible_instances_say_so() {
    // Target 30 cannot be left by anyone.
    let mut v = valid();
    v["uavs"][0]["target_to_exit"][2] = serde_json::Value::Null;
    v["uavs"][0]["target_to_target"][2] = serde_json::json!([null, null, 0.0]);
    v["uavs"][1]["target_to_target"][2] = serde_json::json!([null, null, 0.0]);
    let e = err_of(&v);
    assert!(
        e.starts_with("targets[2]: (id 30) no feasible assignment"),
        "{e}"
    );

    // Both UAVs must take a target (no entry → exit), but there is only one target.
    let v = serde_json::json!({
        "lambda": 0.0, "targets": [5],
        "uavs": [
            {"id": 1, "entry_to_target": [1.0], "target_to_exit": [1.0], "entry_to_exit": null,
             "target_to_target": [[0.0]]},
            {"id": 2, "entry_to_target": [1.0], "target_to_exit": [1.0], "entry_to_exit": null,
             "target_to_target": [[0.0]]}
        ]
    });
    let e = solve_problem_json(&v.to_string()).unwrap_err().to_string();
    assert!(e.contains("no feasible assignment"), "{e}");
}

#[test]
fn never_panics_on_garbage() {
    let base = valid().to_string();
    // Truncations and byte flips of a valid file must give errors, not panics.
    for cut in (0..base.len()).step_by(7) {
        let _ = parse_problem(&base[..cut]);
    }
    let bytes = base.as_bytes();
    for i in (0..bytes.len()).step_by(5) {
        let mut b = bytes.to_vec();
        b[i] = b"x9-,]}\"n"[i % 8];
        if let Ok(s) = String::from_utf8(b) {
            let _ = parse_problem(&s);
        }
    }
}
