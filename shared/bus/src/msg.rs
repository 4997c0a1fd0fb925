//! Every message of the planner processes, defined once. Internal messages (leg jobs and
//! their replies) travel bincode-encoded (`codec`); front-door documents are JSON.

use crate::graph::EdgeRow;
use serde::{Deserialize, Serialize};
use uavmp_pipeline::PlannedLeg;

/// A graph node on the wire (`uavmp_paths::Node`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum WireNode {
    Entry(u32),
    Target(u32),
    Exit(u32),
}

impl From<uavmp_paths::Node> for WireNode {
    fn from(n: uavmp_paths::Node) -> Self {
        use uavmp_paths::Node;
        match n {
            Node::Entry(i) => WireNode::Entry(i),
            Node::Target(i) => WireNode::Target(i),
            Node::Exit(i) => WireNode::Exit(i),
        }
    }
}

impl From<WireNode> for uavmp_paths::Node {
    fn from(n: WireNode) -> Self {
        use uavmp_paths::Node;
        match n {
            WireNode::Entry(i) => Node::Entry(i),
            WireNode::Target(i) => Node::Target(i),
            WireNode::Exit(i) => Node::Exit(i),
        }
    }
}

/// One GPM leg to solve: the mission it belongs to (its validated JSON text, so that a
/// worker needs nothing else), which leg, and the options that fix its numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LegJob {
    pub mission_id: String,
    /// Position of the leg in the mission's list of legs.
    pub leg: u32,
    /// 1 for the first dispatch, +1 for each re-dispatch.
    pub attempt: u32,
    pub mission_json: String,
    pub uav: u32,
    /// Position of the leg in the UAV's route.
    pub index: u32,
    pub from: WireNode,
    pub to: WireNode,
    /// Initial guess name (si, bi, vi, ci, cr).
    pub guess: String,
    /// The coordinator's host id: a worker on the same host sends the trajectory through
    /// iceoryx2 (`local`), any other through zenoh inside the reply.
    pub host: String,
}

impl LegJob {
    pub fn new(
        mission_id: &str,
        leg: u32,
        attempt: u32,
        mission_json: &str,
        l: &PlannedLeg,
        guess: &str,
        host: &str,
    ) -> Self {
        LegJob {
            mission_id: mission_id.into(),
            leg,
            attempt,
            mission_json: mission_json.into(),
            uav: l.uav,
            index: l.index as u32,
            from: l.from.into(),
            to: l.to.into(),
            guess: guess.into(),
            host: host.into(),
        }
    }
}

/// A solved leg: the pipeline's `LegResult` as JSON text (the result document embeds it
/// verbatim, so it is identical to the one `uavmp plan` writes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LegDone {
    pub mission_id: String,
    pub leg: u32,
    pub attempt: u32,
    pub worker: String,
    /// With `local`, nodes and samples are left empty (`local::EMPTY_SERIES`) and sent as
    /// an iceoryx2 sample on the worker's trajectory service.
    pub leg_json: String,
    pub local: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum LegReply {
    Done(LegDone),
    /// The worker could not take the job (bad message, unknown leg, solver panic).
    Rejected {
        reason: String,
    },
}

/// Stage 1 of a mission, for an `edge-cost` process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphJob {
    pub mission_id: String,
    /// 1 for the first try, +1 for each retry.
    pub attempt: u32,
    /// Unique per try (also across coordinator restarts): names the graph's iceoryx2 sample.
    pub nonce: u64,
    pub mission_json: String,
    /// The assigner that will read the graph, when it shares the edge-cost's host: the rows
    /// go to its iceoryx2 service. `None`: the rows come back inline in the reply.
    pub shm_reader: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphDone {
    pub mission_id: String,
    pub attempt: u32,
    pub edges: u32,
    pub feasible: u32,
    pub t_edges_ms: f64,
    /// The edge table, unless it went through shared memory.
    pub inline: Option<Vec<EdgeRow>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum GraphReply {
    Done(GraphDone),
    Rejected { reason: String },
}

/// Stage 2 of a mission, for an `assigner` process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssignJob {
    pub mission_id: String,
    /// The attempt and nonce of the [`GraphJob`] whose graph to read.
    pub attempt: u32,
    pub nonce: u64,
    pub mission_json: String,
    pub time_limit_s: f64,
    pub seed: u64,
    /// The edge table inline; `None`: read it from this assigner's iceoryx2 service.
    pub inline: Option<Vec<EdgeRow>>,
    /// The closed loop's rounds so far: the edges flown and their t_f, which replace the
    /// table's estimates (`CostTable::with_flown`). Empty outside the closed loop.
    pub flown: Vec<FlownEdge>,
}

/// An edge the closed loop has had flown: its flown t_f (s), `None` when GPM could not fly it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlownEdge {
    pub from: WireNode,
    pub to: WireNode,
    pub aircraft: String,
    pub t_f_s: Option<f64>,
}

/// One leg of an assignment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WireLeg {
    pub uav: u32,
    /// Position of the leg in the UAV's route.
    pub index: u32,
    pub from: WireNode,
    pub to: WireNode,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssignDone {
    pub mission_id: String,
    pub attempt: u32,
    /// The assignment as `uavmp assign` prints it (JSON: its optional members do not suit
    /// bincode's fixed layout).
    pub assignment_json: String,
    /// The article's own assignment under the same costs, for the article's mission (JSON).
    pub article_json: Option<String>,
    pub legs: Vec<WireLeg>,
    pub t_assign_ms: f64,
    /// `iceoryx2` or `zenoh`: how the graph arrived.
    pub graph_via: String,
}

/// How an assigner's rejection starts when the graph it was to read from shared memory is
/// not there (another host, a lost sample): the coordinator then sends the graph inline.
pub const GRAPH_NOT_IN_SHARED_MEMORY: &str = "graph not in shared memory";

/// How a stage process's rejection starts when the job, not its mission, is unusable: it
/// does not decode (another version, garbage), its edge table or time limit is broken. The
/// coordinator then counts it and tries another process instead of failing the mission.
pub const BAD_JOB: &str = "bad job";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AssignReply {
    Done(AssignDone),
    Rejected { reason: String },
}

/// Front door: the answer to a submission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubmitReply {
    pub mission_id: String,
}

/// Front door: `uavmp/clients/<client>/missions/<id>/status`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusReply {
    /// `planning`, `running`, `done` or `failed`.
    pub state: String,
    pub legs_done: usize,
    pub legs_total: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Published on `uavmp/clients/<client>/missions/<id>/events` as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// `accepted`, `graph`, `waiting`, `planned`, `leg_done`, `redispatched`, `done` or
    /// `failed` (docs/protocol.md).
    pub event: String,
    pub mission_id: String,
    pub legs_done: usize,
    pub legs_total: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

/// `{"error": "..."}` as bytes.
pub fn error_json(message: &str) -> Vec<u8> {
    serde_json::to_vec(&serde_json::json!({ "error": message })).expect("a string map encodes")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{CodecError, decode, encode};

    fn job() -> LegJob {
        LegJob {
            mission_id: "m1".into(),
            leg: 3,
            attempt: 1,
            mission_json: "{}".into(),
            uav: 2,
            index: 1,
            from: WireNode::Target(4),
            to: WireNode::Exit(2),
            guess: "ci".into(),
            host: "h".into(),
        }
    }

    #[test]
    fn messages_round_trip() {
        let j = job();
        assert_eq!(decode::<LegJob>(&encode(&j).unwrap()).unwrap(), j);
        let r = LegReply::Done(LegDone {
            mission_id: "m1".into(),
            leg: 3,
            attempt: 2,
            worker: "w".into(),
            leg_json: "{\"a\":1}".into(),
            local: false,
        });
        assert_eq!(decode::<LegReply>(&encode(&r).unwrap()).unwrap(), r);
    }

    #[test]
    fn garbage_is_refused_not_panicked_on() {
        let mut bytes = encode(&job()).unwrap();
        assert!(matches!(
            decode::<LegJob>(&bytes[..bytes.len() / 2]),
            Err(CodecError::Decode(_))
        ));
        bytes.push(0);
        assert!(matches!(
            decode::<LegJob>(&bytes),
            Err(CodecError::Trailing(1))
        ));
        // A length prefix that claims ~2^60 bytes must hit the limit, not the allocator.
        let hostile = [0x05, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x0f, 0x41];
        assert!(decode::<LegJob>(&hostile).is_err());
        for n in 0..64u8 {
            let noise: Vec<u8> = (0..200u32).map(|i| (i as u8).wrapping_mul(n) ^ n).collect();
            let _ = decode::<LegJob>(&noise);
            let _ = decode::<LegReply>(&noise);
        }
    }
}
