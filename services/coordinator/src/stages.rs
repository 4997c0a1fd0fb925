//! Stages 1 and 2 of a mission on the stage processes: the coordinator picks a live
//! `edge-cost` and a live `assigner` (a pair on one host when there is one), asks the
//! edge-cost process for the graph — written into the assigner's iceoryx2 service when
//! both share a host, inline over zenoh otherwise — then asks the assigner for the
//! assignment. A process that dies, times out or answers garbage costs one attempt; a
//! graph the assigner cannot find in shared memory is sent inline on the next attempt.

use crate::Coordinator;
use crate::store::StoredLeg;
use std::sync::atomic::Ordering;
use std::time::Duration;
use uavmp_assign::SolutionOutput;
use uavmp_bus::keys::Stage;
use uavmp_bus::msg::GRAPH_NOT_IN_SHARED_MEMORY;
use uavmp_bus::{AssignJob, AssignReply, GraphDone, GraphJob, GraphReply, decode, encode, net};
use uavmp_pipeline::assignment::RouteSetEvaluation;

/// Tries of the two-stage chain before the mission fails.
const ATTEMPTS: u32 = 4;
/// Longest wait for a graph (the 7 × 34 benchmark graph takes about a second).
const GRAPH_TIMEOUT: Duration = Duration::from_secs(300);
/// Added to the job's own time limit for the assignment's reply.
const ASSIGN_SLACK: Duration = Duration::from_secs(60);

/// What stages 1 and 2 hand to stage 3.
pub(crate) struct Head {
    pub assignment: SolutionOutput,
    pub article_assignment: Option<RouteSetEvaluation>,
    pub legs: Vec<StoredLeg>,
    pub t_edges_ms: f64,
    pub t_assign_ms: f64,
}

struct Live {
    host: String,
    id: String,
}

impl Coordinator {
    fn live(&self, stage: Stage) -> Vec<Live> {
        let keys =
            net::alive(&self.session, &stage.all(), Duration::from_secs(2)).unwrap_or_default();
        keys.iter()
            .filter_map(|k| {
                let found = stage.of(k).map(|(host, id)| Live {
                    host: host.into(),
                    id: id.into(),
                });
                if found.is_none() {
                    self.rejected_internal.fetch_add(1, Ordering::Relaxed);
                }
                found
            })
            .collect()
    }

    /// A live edge-cost and a live assigner, on one host if possible; waits for them.
    fn stage_pair(&self, id: &str) -> (Live, Live) {
        let mut told = false;
        loop {
            let (mut ecs, mut asgs) = (self.live(Stage::EdgeCost), self.live(Stage::Assigner));
            if !ecs.is_empty() && !asgs.is_empty() {
                let pick = ecs
                    .iter()
                    .position(|e| asgs.iter().any(|a| a.host == e.host))
                    .unwrap_or(0);
                let ec = ecs.swap_remove(pick);
                let a = asgs.iter().position(|a| a.host == ec.host).unwrap_or(0);
                return (ec, asgs.swap_remove(a));
            }
            if !told {
                let missing = if ecs.is_empty() {
                    "edge-cost"
                } else {
                    "assigner"
                };
                println!("coordinator: mission {id} waits for an {missing} process");
                self.event(
                    id,
                    "waiting",
                    Some(format!("no {missing} process is alive")),
                );
                told = true;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    fn ask<J: serde::Serialize, R: serde::de::DeserializeOwned>(
        &self,
        key: &str,
        job: &J,
        timeout: Duration,
    ) -> Result<R, String> {
        let bytes = encode(job).map_err(|e| e.to_string())?;
        match net::get_once(&self.session, key, bytes, timeout).map_err(|e| e.to_string())? {
            None => Err("no reply (process gone or timed out)".into()),
            Some(Err(e)) => Err(format!("error reply: {}", String::from_utf8_lossy(&e))),
            Some(Ok(b)) => decode::<R>(&b).map_err(|e| {
                self.rejected_internal.fetch_add(1, Ordering::Relaxed);
                format!("garbage reply: {e}")
            }),
        }
    }

    /// Stages 1 and 2 of mission `id`; `Err` is why the mission fails.
    pub(crate) fn stages_1_2(&self, id: &str, mission_json: &str) -> Result<Head, String> {
        let mut inline = false;
        let mut last = String::new();
        for attempt in 1..=ATTEMPTS {
            let (ec, asg) = self.stage_pair(id);
            let shm_reader = (!inline && ec.host == asg.host).then(|| asg.id.clone());
            let job = GraphJob {
                mission_id: id.into(),
                attempt,
                mission_json: mission_json.into(),
                shm_reader,
            };
            let g: GraphDone = match self.ask(&Stage::EdgeCost.jobs(&ec.id), &job, GRAPH_TIMEOUT) {
                Ok(GraphReply::Done(g)) if g.mission_id == id && g.attempt == attempt => g,
                Ok(GraphReply::Done(_)) => {
                    self.rejected_internal.fetch_add(1, Ordering::Relaxed);
                    last = format!("edge-cost {} answered for another job", ec.id);
                    continue;
                }
                Ok(GraphReply::Rejected { reason }) => return Err(format!("stage 1: {reason}")),
                Err(e) => {
                    last = format!("edge-cost {}: {e}", ec.id);
                    eprintln!("coordinator: mission {id}: {last}; trying again");
                    continue;
                }
            };
            let via = if g.inline.is_some() {
                "zenoh"
            } else {
                "iceoryx2"
            };
            self.event(
                id,
                "graph",
                Some(format!(
                    "{} edges ({} feasible) in {:.0} ms by {}, to assigner {} via {via}",
                    g.edges, g.feasible, g.t_edges_ms, ec.id, asg.id
                )),
            );
            let ajob = AssignJob {
                mission_id: id.into(),
                attempt,
                mission_json: mission_json.into(),
                time_limit_s: self.opts.plan.assign_time_limit_s,
                seed: self.opts.plan.seed,
                inline: g.inline,
            };
            let timeout = Duration::from_secs_f64(ajob.time_limit_s) + ASSIGN_SLACK;
            match self.ask(&Stage::Assigner.jobs(&asg.id), &ajob, timeout) {
                Ok(AssignReply::Done(a)) if a.mission_id == id && a.attempt == attempt => {
                    let assignment = serde_json::from_str(&a.assignment_json)
                        .map_err(|e| format!("stage 2: the assignment does not parse: {e}"))?;
                    let article_assignment = a
                        .article_json
                        .as_deref()
                        .map(serde_json::from_str)
                        .transpose()
                        .map_err(|e| format!("stage 2: the article's routes do not parse: {e}"))?;
                    return Ok(Head {
                        assignment,
                        article_assignment,
                        legs: a
                            .legs
                            .iter()
                            .map(|l| StoredLeg {
                                uav: l.uav,
                                index: l.index,
                                from: l.from,
                                to: l.to,
                            })
                            .collect(),
                        t_edges_ms: g.t_edges_ms,
                        t_assign_ms: a.t_assign_ms,
                    });
                }
                Ok(AssignReply::Done(_)) => {
                    self.rejected_internal.fetch_add(1, Ordering::Relaxed);
                    last = format!("assigner {} answered for another job", asg.id);
                }
                Ok(AssignReply::Rejected { reason })
                    if reason.starts_with(GRAPH_NOT_IN_SHARED_MEMORY) =>
                {
                    last = format!("assigner {}: {reason}", asg.id);
                    eprintln!("coordinator: mission {id}: {last}; sending the graph inline");
                    inline = true;
                }
                Ok(AssignReply::Rejected { reason }) => return Err(format!("stage 2: {reason}")),
                Err(e) => {
                    last = format!("assigner {}: {e}", asg.id);
                    eprintln!("coordinator: mission {id}: {last}; trying again");
                }
            }
        }
        Err(format!("stages 1–2 failed {ATTEMPTS} times, last: {last}"))
    }
}
