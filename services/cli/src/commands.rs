//! The subcommands: each reads its input, calls a stage library and prints JSON or a summary.

use anyhow::{Context, Result};
use serde_json::json;
use std::path::Path;
use uavmp_model::{Mission, PAPER_MISSION_JSON, PathRequest, load_mission, parse_mission};
use uavmp_paths::{EdgeRecord, graph, mission_graph};

fn print_json(v: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    println!("{text}");
    Ok(())
}

pub fn edges(mission: &Path, _problem: bool, no_samples: bool) -> Result<()> {
    let m = load_mission(mission)?;
    let edges = mission_graph(&m);
    let records: Vec<EdgeRecord> = edges
        .iter()
        .map(|e| {
            let mut r = e.record();
            if no_samples {
                r.samples.clear();
            }
            r
        })
        .collect();
    print_json(&json!({"mission": m.name, "edges": records}))
}

pub fn path(request: &Path) -> Result<()> {
    let text = std::fs::read_to_string(request)
        .with_context(|| format!("cannot read {}", request.display()))?;
    let req = PathRequest::parse(&request.display().to_string(), &text)?;
    let spec = graph::EdgeSpec {
        from: graph::Node::Entry(0),
        to: graph::Node::Exit(0),
        aircraft: "request".into(),
        from_state: req.from.to_rad(),
        to_state: req.to.to_rad(),
    };
    let edge = graph::plan_edge(&spec, &req.obstacles, &req.aircraft());
    let mut rec = edge.record();
    rec.from = "from".into();
    rec.to = "to".into();
    print_json(&rec)
}

fn load_or_default(mission: Option<&Path>) -> Result<Mission> {
    Ok(match mission {
        Some(p) => load_mission(p)?,
        None => parse_mission("embedded paper-3uav-5tgt", PAPER_MISSION_JSON)?,
    })
}

pub fn plan(mission: Option<&Path>, out: &Path) -> Result<()> {
    let m = load_or_default(mission)?;
    let t0 = std::time::Instant::now();
    let edges = mission_graph(&m);
    let edge_ms = t0.elapsed().as_secs_f64() * 1e3;
    let feasible = edges.iter().filter(|e| e.result.is_ok()).count();
    let avoiding = edges
        .iter()
        .filter(|e| e.result.as_ref().is_ok_and(|p| p.avoids_obstacles))
        .count();
    println!(
        "mission {}: {} UAVs, {} targets, {} obstacles",
        m.name,
        m.uavs.len(),
        m.targets.len(),
        m.obstacles.len()
    );
    println!(
        "stage 1: {} edges ({} feasible, {} avoid obstacles) in {:.1} ms",
        edges.len(),
        feasible,
        avoiding,
        edge_ms
    );
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let records: Vec<EdgeRecord> = edges.iter().map(|e| e.record()).collect();
    let result = json!({"mission": m.name, "edges": records, "timings_ms": {"edges": edge_ms}});
    let file = out.join("result.json");
    std::fs::write(&file, serde_json::to_string_pretty(&result)?)
        .with_context(|| format!("cannot write {}", file.display()))?;
    println!("result written to {}", file.display());
    Ok(())
}
