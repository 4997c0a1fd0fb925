//! The assigner process (stage 2): takes a mission and its edge table per job — the table
//! read in place from its own iceoryx2 service where the edge-cost process wrote it, or
//! inline from the zenoh job — solves the assignment and replies with it and the legs to
//! fly. Any input it cannot use is answered with `Rejected`; none stops it.

use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};
use uavmp_bus::graph::{EdgeRow, GraphSubscriber, aircraft_types, cost_table};
use uavmp_bus::keys::Stage;
use uavmp_bus::local::mission_hash;
use uavmp_bus::{AssignDone, AssignJob, AssignReply, BusError, WireLeg, ZenohArgs, net};
use uavmp_model::{Mission, parse_mission};
use uavmp_paths::Node;
use uavmp_pipeline::{PlanOptions, assign_mission};

use uavmp_bus::msg::{BAD_JOB, GRAPH_NOT_IN_SHARED_MEMORY};

/// How long a job waits for its graph sample in shared memory (the edge-cost process sends
/// it before it answers the coordinator, so it is normally there already).
const SHM_PATIENCE: Duration = Duration::from_millis(200);
/// Longest time limit a job may ask for.
const MAX_TIME_LIMIT_S: f64 = 600.0;
/// Longest flown t_f (s) a job may carry: about a day, far beyond any leg.
const MAX_FLOWN_S: f64 = 1e5;

/// The job's flown edges as `CostTable::with_flown` takes them, each checked: an edge of
/// the table, a t_f finite, positive and at most `MAX_FLOWN_S`, no edge twice.
fn flown_of<'a>(
    job: &AssignJob,
    table: &uavmp_pipeline::assignment::CostTable<'a>,
    types: &'a [String],
) -> Result<HashMap<(Node, Node, &'a str), Option<f64>>, String> {
    let mut out = HashMap::new();
    for (k, f) in job.flown.iter().enumerate() {
        let bad = |why: String| format!("{BAD_JOB}: flown edge {k}: {why}");
        let ty = types
            .iter()
            .find(|t| **t == f.aircraft)
            .ok_or_else(|| bad(format!("aircraft type {:?} is not the fleet's", f.aircraft)))?;
        let (from, to) = (Node::from(f.from), Node::from(f.to));
        if !table.contains(from, to, ty) {
            return Err(bad(format!(
                "{from:?} → {to:?} is not an edge of the graph"
            )));
        }
        if let Some(t) = f.t_f_s
            && !(t.is_finite() && t > 0.0 && t <= MAX_FLOWN_S)
        {
            return Err(bad(format!("t_f_s {t} is outside (0, {MAX_FLOWN_S}]")));
        }
        if out.insert((from, to, ty.as_str()), f.t_f_s).is_some() {
            return Err(bad("the edge is listed twice".into()));
        }
    }
    Ok(out)
}

fn solve(m: &Mission, job: &AssignJob, rows: &[EdgeRow]) -> Result<AssignDone, String> {
    let types = aircraft_types(m);
    let costs = cost_table(&types, rows).map_err(|e| format!("{BAD_JOB}: {e}"))?;
    let costs = match flown_of(job, &costs, &types)? {
        f if f.is_empty() => costs,
        f => costs.with_flown(&f),
    };
    let opts = PlanOptions {
        seed: job.seed,
        assign_time_limit_s: job.time_limit_s,
        ..PlanOptions::default()
    };
    let a = catch_unwind(AssertUnwindSafe(|| assign_mission(m, &costs, &opts)))
        .map_err(|_| format!("the assignment panicked on mission {}", job.mission_id))?
        .map_err(|e| e.to_string())?;
    Ok(AssignDone {
        mission_id: job.mission_id.clone(),
        attempt: job.attempt,
        assignment_json: serde_json::to_string(&a.assignment).map_err(|e| e.to_string())?,
        article_json: a
            .article_assignment
            .as_ref()
            .map(serde_json::to_string)
            .transpose()
            .map_err(|e| e.to_string())?,
        legs: a
            .legs
            .iter()
            .map(|&(uav, index, from, to)| WireLeg {
                uav,
                index: index as u32,
                from: from.into(),
                to: to.into(),
            })
            .collect(),
        t_assign_ms: a.t_assign_ms,
        graph_via: String::new(),
    })
}

/// Solves one job; the graph from the job or from `shm`.
pub fn assign_job(job: &AssignJob, shm: Option<&GraphSubscriber>) -> Result<AssignDone, String> {
    if !(job.time_limit_s.is_finite()
        && job.time_limit_s > 0.0
        && job.time_limit_s <= MAX_TIME_LIMIT_S)
    {
        return Err(format!(
            "{BAD_JOB}: time_limit_s {} is outside (0, {MAX_TIME_LIMIT_S}]",
            job.time_limit_s
        ));
    }
    let m = parse_mission("job mission", &job.mission_json).map_err(|e| e.to_string())?;
    if let Some(rows) = &job.inline {
        let mut d = solve(&m, job, rows)?;
        d.graph_via = "zenoh".into();
        return Ok(d);
    }
    let Some(sub) = shm else {
        return Err(format!(
            "{GRAPH_NOT_IN_SHARED_MEMORY}: this assigner has no iceoryx2 service"
        ));
    };
    let t0 = Instant::now();
    let hash = mission_hash(&job.mission_id);
    loop {
        // The rows are read where the edge-cost process wrote them. A sample that cannot be
        // read counts as missing: the coordinator then sends the graph inline.
        match sub
            .with_graph(hash, job.nonce, |rows| solve(&m, job, rows))
            .map_err(|e| format!("{GRAPH_NOT_IN_SHARED_MEMORY}: {e}"))?
        {
            Some(d) => {
                let mut d = d?;
                d.graph_via = "iceoryx2".into();
                return Ok(d);
            }
            None if t0.elapsed() < SHM_PATIENCE => std::thread::sleep(Duration::from_millis(5)),
            None => {
                return Err(format!(
                    "{GRAPH_NOT_IN_SHARED_MEMORY}: no graph of mission {} attempt {}",
                    job.mission_id, job.attempt
                ));
            }
        }
    }
}

/// Runs the process until it is stopped.
pub fn run(id: &str, zenoh: &ZenohArgs, host: &str) -> Result<(), BusError> {
    uavmp_bus::process::start("assigner", id, host)?;
    // Subscribed before the liveliness token is declared, so no graph for us is missed.
    let shm = GraphSubscriber::create(id)
        .inspect_err(|e| tracing::warn!("assigner {id}: no iceoryx2 ({e}); graphs come by zenoh"))
        .ok();
    let session = net::open_session(zenoh, Duration::from_secs(30))?;
    let (mut done, mut rejected) = (0u64, 0u64);
    net::serve_jobs(
        &session,
        &Stage::Assigner.jobs(id),
        &Stage::Assigner.token(host, id),
        &format!("assigner {id} ready"),
        |job: Result<AssignJob, String>| {
            let r = job
                .map_err(|e| format!("{BAD_JOB}: not an assignment job: {e}"))
                .and_then(|job| assign_job(&job, shm.as_ref()));
            match r {
                Ok(d) => {
                    done += 1;
                    tracing::info!(
                        "assigner {id}: mission {} attempt {}: {} legs in {:.0} ms, graph via {} ({done} done)",
                        d.mission_id,
                        d.attempt,
                        d.legs.len(),
                        d.t_assign_ms,
                        d.graph_via
                    );
                    AssignReply::Done(d)
                }
                Err(reason) => {
                    rejected += 1;
                    tracing::warn!("assigner {id}: rejected ({rejected} so far): {reason}");
                    AssignReply::Rejected { reason }
                }
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use uavmp_bus::graph::edge_rows;
    use uavmp_model::PAPER_MISSION_JSON;

    fn job(rows: Option<Vec<EdgeRow>>) -> AssignJob {
        AssignJob {
            mission_id: "m".into(),
            attempt: 1,
            nonce: 7,
            mission_json: PAPER_MISSION_JSON.into(),
            time_limit_s: 1.0,
            seed: 1,
            inline: rows,
            flown: Vec::new(),
        }
    }

    #[test]
    fn inline_graph_gives_the_in_process_assignment_and_bad_jobs_are_named() {
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let rows = edge_rows(&m, &uavmp_paths::mission_graph(&m));
        let d = assign_job(&job(Some(rows.clone())), None).unwrap();
        let head = uavmp_pipeline::plan_head(&m, &PlanOptions::default()).unwrap();
        assert_eq!(
            d.assignment_json,
            serde_json::to_string(&head.assignment).unwrap()
        );
        assert_eq!(d.legs.len(), head.legs.len());
        let mut j = job(Some(rows));
        j.time_limit_s = f64::NAN;
        let e = assign_job(&j, None).unwrap_err();
        assert!(e.starts_with(BAD_JOB) && e.contains("time_limit_s"), "{e}");
        let e = assign_job(&job(None), None).unwrap_err();
        assert!(e.starts_with(GRAPH_NOT_IN_SHARED_MEMORY), "{e}");
        let mut j = job(Some(vec![EdgeRow::default(); 2]));
        j.inline.as_mut().unwrap()[1].from_kind = 5;
        let e = assign_job(&j, None).unwrap_err();
        assert!(e.starts_with(BAD_JOB) && e.contains("edge row 1"), "{e}");
    }

    #[test]
    fn flown_edges_replace_estimates_and_bad_ones_are_named() {
        use uavmp_bus::FlownEdge;
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let rows = edge_rows(&m, &uavmp_paths::mission_graph(&m));
        let first = assign_job(&job(Some(rows.clone())), None).unwrap();
        // The first leg of the assignment could not be flown: the next assignment avoids it.
        let l = first.legs[0];
        let failed = FlownEdge {
            from: l.from,
            to: l.to,
            aircraft: "default".into(),
            t_f_s: None,
        };
        let mut j = job(Some(rows.clone()));
        j.flown = vec![failed.clone()];
        let again = assign_job(&j, None).unwrap();
        assert!(
            !again.legs.iter().any(|x| x.from == l.from && x.to == l.to),
            "{:?}",
            again.legs
        );
        let bad = |f: FlownEdge| {
            let mut j = job(Some(rows.clone()));
            j.flown = vec![f];
            assign_job(&j, None).unwrap_err()
        };
        let e = bad(FlownEdge {
            t_f_s: Some(f64::NAN),
            ..failed.clone()
        });
        assert!(
            e.starts_with(BAD_JOB) && e.contains("flown edge 0: t_f_s"),
            "{e}"
        );
        let e = bad(FlownEdge {
            aircraft: "glider".into(),
            ..failed.clone()
        });
        assert!(e.contains("aircraft type"), "{e}");
        let e = bad(FlownEdge {
            to: uavmp_bus::WireNode::Target(99),
            ..failed
        });
        assert!(e.contains("not an edge of the graph"), "{e}");
    }
}
