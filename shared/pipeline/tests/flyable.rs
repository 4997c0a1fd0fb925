//! The exported trajectory is what is flown (docs/method.md "The flown trajectory"): one
//! seeded leg of each class of the article's random study (seed 1, leg 0),
//! solved from CI, their LEG
//! documents read back as JSON and checked here by a fixed-step RK4 integrator of the
//! test's own over the exported control history: bounds at every 0.1 s, clearance, the end
//! state, and every 1-s sample reproduced from the one before. Missions with many domes
//! (220 targets and 48 domes, 256 domes) pass validation, give a leg the domes near it and
//! plan it.

use serde_json::Value;
use uavmp_gpm::LegOptions;
use uavmp_gpm::aircraft_leg::{DOME_REACH_M, domes_near};
use uavmp_gpm::transcription::MAX_PATH;
use uavmp_model::random::{RandomMissionSpec, random_mission};
use uavmp_model::{Aircraft, Mission, Obstacle, StateRad};
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::GuessKind;
use uavmp_paths::{Node, PlannedPath};
use uavmp_pipeline::legs::solve_leg_from;
use uavmp_pipeline::plan::plan_leg_edge;

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(nums).collect()
}

/// The exported history: `control[i]` held from `t_s[i]` to `t_s[i+1]`.
struct History {
    t: Vec<f64>,
    u: Vec<Vec<f64>>,
}

impl History {
    fn at(&self, t: f64) -> &[f64] {
        let i = self
            .t
            .partition_point(|&b| b <= t)
            .clamp(1, self.t.len() - 1)
            - 1;
        &self.u[i]
    }
    /// RK4 from (t0, x0) to t1 in steps ≤ 0.005 s that end on every breakpoint.
    fn fly(&self, ac: &Aircraft, x0: &[f64], t0: f64, t1: f64) -> Vec<f64> {
        let mut stops: Vec<f64> = self
            .t
            .iter()
            .cloned()
            .filter(|b| *b > t0 && *b < t1)
            .collect();
        stops.push(t1);
        let f =
            |x: &[f64], u: &[f64]| ac.state_derivative(&x.try_into().unwrap(), &[u[0], u[1], u[2]]);
        let mut x = x0.to_vec();
        let mut t = t0;
        for s in stops {
            let n = ((s - t) / 0.005).ceil().max(1.0) as usize;
            let h = (s - t) / n as f64;
            let u = self.at(0.5 * (t + s)).to_vec();
            for _ in 0..n {
                let k1 = f(&x, &u);
                let x2: Vec<f64> = (0..8).map(|i| x[i] + 0.5 * h * k1[i]).collect();
                let k2 = f(&x2, &u);
                let x3: Vec<f64> = (0..8).map(|i| x[i] + 0.5 * h * k2[i]).collect();
                let k3 = f(&x3, &u);
                let x4: Vec<f64> = (0..8).map(|i| x[i] + h * k3[i]).collect();
                let k4 = f(&x4, &u);
                for i in 0..8 {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            t = s;
        }
        x
    }
}

fn check(
    name: &str,
    ac: &Aircraft,
    from: &StateRad,
    to: &StateRad,
    domes: &[Obstacle],
    cbc: Option<&PlannedPath>,
) {
    let run = solve_leg_from(
        GuessKind::Ci,
        from,
        to,
        domes,
        ac,
        cbc,
        &LegOptions::default(),
    )
    .expect("a guess");
    let doc: Value = serde_json::from_str(&serde_json::to_string(&run.output()).unwrap()).unwrap();
    assert_eq!(doc["status"], "converged", "{name}: {}", doc["reason"]);
    let ch = &doc["control_history"];
    assert_eq!(ch["interpolation"], "previous", "{name}");
    let h = History {
        t: nums(&ch["t_s"]),
        u: rows(&ch["control"]),
    };
    let t_f = doc["t_f_s"].as_f64().unwrap();
    assert!(
        (h.t[h.t.len() - 1] - t_f).abs() < 1e-9,
        "{name}: history ends at t_f"
    );
    let st = rows(&doc["samples"]["state"]);
    let ts = nums(&doc["samples"]["t_s"]);
    // The samples start at the leg's start state.
    let s0 = [from.x, from.y, from.h, from.v, from.pitch];
    for (i, v) in s0.iter().enumerate() {
        assert!((st[0][i] - v).abs() < 1e-6, "{name}: sample 0 state {i}");
    }
    // Every 1-s sample interval from its sample.
    for i in 0..ts.len() - 1 {
        assert!(
            ts[i + 1] - ts[i] <= 1.0 + 1e-9,
            "{name}: samples ≤ 1 s apart"
        );
        let x = h.fly(ac, &st[i], ts[i], ts[i + 1]);
        let n = &st[i + 1];
        let dp = ((x[0] - n[0]).powi(2) + (x[1] - n[1]).powi(2) + (x[2] - n[2]).powi(2)).sqrt();
        assert!(
            dp <= 1.0 && (x[3] - n[3]).abs() <= 0.05,
            "{name}: sample {i}: {dp} m, {} m/s",
            x[3] - n[3]
        );
    }
    // The whole leg on a 0.1-s grid: bounds within 0.5 % of their range, clearance.
    let sb = [
        (2, ac.h_min_m, ac.h_max_m),
        (3, ac.speed_min_mps, ac.speed_max_mps),
        (4, -ac.pitch_max_rad, ac.pitch_max_rad),
        (6, ac.alpha_min_rad, ac.alpha_max_rad),
        (7, -ac.roll_max_rad, ac.roll_max_rad),
    ];
    let cb = [
        (0, -ac.alpha_rate_max_rps, ac.alpha_rate_max_rps),
        (1, -ac.roll_rate_max_rps, ac.roll_rate_max_rps),
        (2, ac.throttle_min, ac.throttle_max),
    ];
    let within =
        |v: f64, lo: f64, hi: f64| v >= lo - 0.005 * (hi - lo) && v <= hi + 0.005 * (hi - lo);
    for u in &h.u {
        for &(k, lo, hi) in &cb {
            assert!(within(u[k], lo, hi), "{name}: control {k} = {}", u[k]);
        }
    }
    let mut x = st[0].clone();
    let steps = (t_f / 0.1).ceil() as usize;
    for i in 0..steps {
        let (a, b) = (
            t_f * i as f64 / steps as f64,
            t_f * (i + 1) as f64 / steps as f64,
        );
        x = h.fly(ac, &x, a, b);
        for &(k, lo, hi) in &sb {
            assert!(
                within(x[k], lo, hi),
                "{name}: state {k} = {} at {b:.1} s",
                x[k]
            );
        }
        for o in domes {
            assert!(
                o.clearance([x[0], x[1], x[2]]) >= 0.0,
                "{name}: inside a dome at {b:.1} s"
            );
        }
    }
    let e = [to.x, to.y, to.h];
    let miss = ((x[0] - e[0]).powi(2) + (x[1] - e[1]).powi(2) + (x[2] - e[2]).powi(2)).sqrt();
    assert!(
        miss <= 12.0 && (x[3] - to.v).abs() <= 0.5,
        "{name}: end misses by {miss} m"
    );
}

#[test]
fn one_leg_of_each_class_flies_as_exported() {
    let ac = Aircraft::default();
    for class in LegClass::ALL {
        let leg = random_legs(class, 1, 1, &ac).pop().expect("a leg");
        check(class.name(), &ac, &leg.from, &leg.to, &leg.obstacles, None);
    }
}

/// A mission of the generator's, written out and read back as a user's file would be.
fn written_and_read(spec: &RandomMissionSpec) -> Mission {
    let m = random_mission(spec);
    let text = serde_json::to_string(&m).unwrap();
    uavmp_model::parse_mission("generated", &text).expect("the generated mission is valid")
}

#[test]
fn missions_with_many_domes_fly_their_legs_with_the_domes_near_them() {
    let big = written_and_read(&RandomMissionSpec {
        uavs: 3,
        targets: 220,
        obstacles: 48,
        seed: 7,
    });
    assert_eq!((big.targets.len(), big.obstacles.len()), (220, 48));
    let domes = written_and_read(&RandomMissionSpec {
        uavs: 2,
        targets: 8,
        obstacles: 256,
        seed: 3,
    });
    assert_eq!(
        domes.obstacles.len(),
        256,
        "the generator placed every dome"
    );
    for m in [&big, &domes] {
        // The first leg of UAV 1 to its nearest target (the generator puts entries far from
        // most targets).
        let en = m.uavs[0].entry;
        let dist = |t: &uavmp_model::Target| (t.state.x_m - en.x_m).hypot(t.state.y_m - en.y_m);
        let to = m
            .targets
            .iter()
            .min_by(|a, b| dist(a).total_cmp(&dist(b)))
            .unwrap()
            .id;
        let e = plan_leg_edge(m, m.uavs[0].id, Node::Entry(m.uavs[0].id), Node::Target(to))
            .expect("the edge");
        let path = e.result.as_ref().expect("a CBC path");
        let ac = m.aircraft_type(&e.spec.aircraft);
        let g = uavmp_paths::guess::build(
            GuessKind::Ci,
            &e.spec.from_state,
            &e.spec.to_state,
            &m.obstacles,
            &ac,
            Some(path),
        )
        .unwrap();
        let near = domes_near(&ac, &m.obstacles, &g.states);
        assert!(near.len() <= MAX_PATH, "{}: {} domes", m.name, near.len());
        // Exactly the domes within reach of the guess, the rest left out.
        for o in &m.obstacles {
            let d = g
                .states
                .iter()
                .map(|x| (x[0] - o.x_m).hypot(x[1] - o.y_m))
                .fold(f64::INFINITY, f64::min)
                - o.radius_m;
            let reaches = o.keep_out_radius(ac.h_min_m) > 0.0 && d <= DOME_REACH_M;
            assert_eq!(near.contains(o), reaches, "{}: dome {o:?} at {d} m", m.name);
        }
        // Stage 3 on it, checked against every dome of the mission.
        check(
            &format!("{} entry → target {to}", m.name),
            &ac,
            &e.spec.from_state,
            &e.spec.to_state,
            &m.obstacles,
            Some(path),
        );
    }
}
