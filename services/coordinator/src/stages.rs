//! Stages 1 and 2 of a mission on the stage processes: the coordinator picks a live
//! `edge-cost` and a live `assigner` (a pair on one host when there is one), asks the
//! edge-cost process for the graph — written into the assigner's iceoryx2 service when
//! both share a host, inline over zenoh otherwise — then asks the assigner for the
//! assignment, and checks its legs against the assignment and the mission.
//! A process that is missing, dies, times out or answers garbage makes the try
//! [`StageError::Transient`]: the planner puts the mission back in its queue and serves
//! other missions meanwhile. A graph the assigner cannot find in shared memory is sent
//! inline on the next try. Only a rejection of the mission itself fails it.

use crate::Coordinator;
use crate::store::StoredLeg;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use uavmp_assign::SolutionOutput;
use uavmp_bus::keys::Stage;
use uavmp_bus::msg::{BAD_JOB, GRAPH_NOT_IN_SHARED_MEMORY};
use uavmp_bus::{
    AssignDone, AssignJob, AssignReply, GraphDone, GraphJob, GraphReply, WireLeg, decode, encode,
    net,
};
use uavmp_model::Mission;
use uavmp_pipeline::assignment::RouteSetEvaluation;
use uavmp_pipeline::plan::legs_of;

/// Tries of the two-stage chain in one turn of the planner.
const TRIES: u32 = 3;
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

pub(crate) enum StageError {
    /// The mission cannot be planned (a stage process rejected it): it fails.
    Mission(String),
    /// No process, or none that answered usefully: plan the mission again later.
    Transient(String),
}

struct Live {
    host: String,
    id: String,
}

/// A number no earlier try used, also across restarts of the coordinator.
fn nonce() -> u64 {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    t ^ COUNTER
        .fetch_add(1, Ordering::Relaxed)
        .wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

impl Coordinator {
    fn live(&self, stage: Stage) -> Vec<Live> {
        let keys = net::alive(&self.session, &stage.all(), Duration::from_secs(2))
            .inspect_err(|e| tracing::warn!("coordinator: liveliness of {}: {e}", stage.name()))
            .unwrap_or_default();
        keys.iter()
            .filter_map(|k| stage.of(k))
            .map(|(host, id)| Live {
                host: host.into(),
                id: id.into(),
            })
            .collect()
    }

    /// A live edge-cost and a live assigner, on one host if possible, avoiding the ids in
    /// `avoid` (processes that just failed) when there are others.
    fn stage_pair(&self, avoid: &[String]) -> Result<(Live, Live), String> {
        let pick = |mut v: Vec<Live>, host: Option<&str>| {
            v.sort_by_key(|l| (avoid.contains(&l.id), host.is_some_and(|h| h != l.host)));
            v.into_iter().next()
        };
        let asgs = self.live(Stage::Assigner);
        let ecs = self.live(Stage::EdgeCost);
        let ec = pick(ecs, None).ok_or("no edge-cost process is alive")?;
        let Some(asg) = pick(asgs, Some(&ec.host)) else {
            return Err("no assigner process is alive".into());
        };
        Ok((ec, asg))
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

    /// The assigner's answer as a plan, or why it is garbage: its documents must parse and
    /// its legs must be the legs of its assignment in this mission.
    fn check_assignment(m: &Mission, a: AssignDone, g: &GraphDone) -> Result<Head, String> {
        let assignment: SolutionOutput = serde_json::from_str(&a.assignment_json)
            .map_err(|e| format!("the assignment does not parse: {e}"))?;
        let article_assignment = a
            .article_json
            .as_deref()
            .map(serde_json::from_str)
            .transpose()
            .map_err(|e| format!("the article's routes do not parse: {e}"))?;
        let expected: Vec<WireLeg> = legs_of(m, &assignment)
            .into_iter()
            .map(|(uav, index, from, to)| WireLeg {
                uav,
                index: index as u32,
                from: from.into(),
                to: to.into(),
            })
            .collect();
        if expected != a.legs {
            return Err(format!(
                "{} legs do not match the {} legs of its assignment",
                a.legs.len(),
                expected.len()
            ));
        }
        Ok(Head {
            assignment,
            article_assignment,
            legs: a.legs,
            t_edges_ms: g.t_edges_ms,
            t_assign_ms: a.t_assign_ms,
        })
    }

    /// A stage process answered garbage, for another job, or rejected the job itself: counted
    /// with the other rejected internal messages and logged; returns the message.
    fn bad_answer(&self, id: &str, why: String) -> String {
        self.rejected_internal.fetch_add(1, Ordering::Relaxed);
        tracing::warn!("coordinator: mission {id}: {why}");
        why
    }

    /// Stages 1 and 2 of mission `id`; the assignment under `flown` in the closed loop.
    pub(crate) fn stages_1_2(
        &self,
        id: &str,
        m: &Mission,
        mission_json: &str,
        flown: &[uavmp_bus::FlownEdge],
    ) -> Result<Head, StageError> {
        let mut inline = false;
        let mut avoid: Vec<String> = Vec::new();
        let mut last = String::new();
        for attempt in 1..=TRIES {
            if attempt > 1 {
                // 1 s, then 2 s (docs/protocol.md).
                std::thread::sleep(Duration::from_millis(500 << (attempt - 1)));
            }
            let (ec, asg) = self.stage_pair(&avoid).map_err(StageError::Transient)?;
            let nonce = nonce();
            let shm_reader = (!inline && ec.host == asg.host).then(|| asg.id.clone());
            let job = GraphJob {
                mission_id: id.into(),
                attempt,
                nonce,
                mission_json: mission_json.into(),
                shm_reader,
            };
            let g: GraphDone = match self.ask(&Stage::EdgeCost.jobs(&ec.id), &job, GRAPH_TIMEOUT) {
                Ok(GraphReply::Done(g)) if g.mission_id == id && g.attempt == attempt => g,
                Ok(GraphReply::Done(_)) => {
                    last = self
                        .bad_answer(id, format!("edge-cost {} answered for another job", ec.id));
                    avoid.push(ec.id);
                    continue;
                }
                Ok(GraphReply::Rejected { reason }) if reason.starts_with(BAD_JOB) => {
                    last = self.bad_answer(id, format!("edge-cost {}: {reason}", ec.id));
                    avoid.push(ec.id);
                    continue;
                }
                Ok(GraphReply::Rejected { reason }) => {
                    return Err(StageError::Mission(format!("stage 1: {reason}")));
                }
                Err(e) => {
                    last = format!("edge-cost {}: {e}", ec.id);
                    tracing::warn!("coordinator: mission {id}: {last}");
                    avoid.push(ec.id);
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
                nonce,
                mission_json: mission_json.into(),
                time_limit_s: self.opts.plan.assign_time_limit_s,
                seed: self.opts.plan.seed,
                inline: g.inline.clone(),
                flown: flown.to_vec(),
            };
            let timeout = Duration::from_secs_f64(ajob.time_limit_s) + ASSIGN_SLACK;
            match self.ask(&Stage::Assigner.jobs(&asg.id), &ajob, timeout) {
                Ok(AssignReply::Done(a)) if a.mission_id == id && a.attempt == attempt => {
                    match Self::check_assignment(m, a, &g) {
                        Ok(head) => return Ok(head),
                        Err(e) => {
                            last =
                                self.bad_answer(id, format!("assigner {}: garbage: {e}", asg.id));
                            avoid.push(asg.id);
                        }
                    }
                }
                Ok(AssignReply::Done(_)) => {
                    last = self
                        .bad_answer(id, format!("assigner {} answered for another job", asg.id));
                    avoid.push(asg.id);
                }
                Ok(AssignReply::Rejected { reason })
                    if reason.starts_with(GRAPH_NOT_IN_SHARED_MEMORY) =>
                {
                    last = format!("assigner {}: {reason}", asg.id);
                    tracing::warn!("coordinator: mission {id}: {last}; sending the graph inline");
                    inline = true;
                }
                Ok(AssignReply::Rejected { reason }) if reason.starts_with(BAD_JOB) => {
                    last = self.bad_answer(id, format!("assigner {}: {reason}", asg.id));
                    avoid.push(asg.id);
                }
                Ok(AssignReply::Rejected { reason }) => {
                    return Err(StageError::Mission(format!("stage 2: {reason}")));
                }
                Err(e) => {
                    last = format!("assigner {}: {e}", asg.id);
                    tracing::warn!("coordinator: mission {id}: {last}");
                    avoid.push(asg.id);
                }
            }
        }
        Err(StageError::Transient(format!(
            "{TRIES} tries of stages 1-2 failed, last: {last}"
        )))
    }
}
