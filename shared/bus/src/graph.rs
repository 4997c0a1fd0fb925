//! The edge table of a mission (stage 1's output, stage 2's input) as `#[repr(C)]` rows, and
//! its same-host carrier: the `edge-cost` process writes the rows straight into a loaned
//! iceoryx2 slice on the service of the `assigner` that will read them
//! (`uavmp/graphs/<assigner id>`), and the assigner builds its cost table from the rows in
//! place. Across hosts the same rows travel inside the zenoh messages (`msg`).
// `derive(ZeroCopySend)` expands to an `unsafe impl`; the rows are plain integers and f64s
// with no pointers, which is what that trait asks for.
#![allow(unsafe_code)]

use crate::BusError;
use crate::local::{iox, node};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use uavmp_model::Mission;
use uavmp_paths::Edge;
use uavmp_paths::Node as GraphNode;
use uavmp_pipeline::CostTable;

/// One edge: its end nodes (kind 0 entry, 1 target, 2 exit; and the id), its aircraft type
/// (an index into [`aircraft_types`] of the mission), and its stage-1 estimate.
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("uavmp::EdgeRow")]
pub struct EdgeRow {
    pub from_kind: u32,
    pub from_id: u32,
    pub to_kind: u32,
    pub to_id: u32,
    pub aircraft: u32,
    /// 1 when the CBC planner found a path, 0 otherwise (then cost and length are NaN).
    pub feasible: u32,
    pub cost_s: f64,
    pub length_m: f64,
}

/// Which job a graph sample belongs to: the mission and the job's nonce (unique per try,
/// also across coordinator restarts).
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("uavmp::GraphHeader")]
pub struct GraphHeader {
    pub mission_hash: u64,
    pub nonce: u64,
    pub edges: u32,
}

/// The aircraft types of a mission's UAVs, sorted, each once: what [`EdgeRow::aircraft`]
/// indexes.
pub fn aircraft_types(m: &Mission) -> Vec<String> {
    let mut v: Vec<String> = m.uavs.iter().map(|u| u.aircraft.clone()).collect();
    v.sort();
    v.dedup();
    v
}

fn node_code(n: GraphNode) -> (u32, u32) {
    match n {
        GraphNode::Entry(i) => (0, i),
        GraphNode::Target(i) => (1, i),
        GraphNode::Exit(i) => (2, i),
    }
}

fn node_of(kind: u32, id: u32) -> Option<GraphNode> {
    match kind {
        0 => Some(GraphNode::Entry(id)),
        1 => Some(GraphNode::Target(id)),
        2 => Some(GraphNode::Exit(id)),
        _ => None,
    }
}

/// The rows of a planned graph.
pub fn edge_rows(m: &Mission, edges: &[Edge]) -> Vec<EdgeRow> {
    let types = aircraft_types(m);
    edges
        .iter()
        .map(|e| {
            let (from_kind, from_id) = node_code(e.spec.from);
            let (to_kind, to_id) = node_code(e.spec.to);
            let cost = e.cost_s();
            EdgeRow {
                from_kind,
                from_id,
                to_kind,
                to_id,
                aircraft: types
                    .iter()
                    .position(|t| *t == e.spec.aircraft)
                    .unwrap_or(usize::MAX) as u32,
                feasible: cost.is_some() as u32,
                cost_s: cost.unwrap_or(f64::NAN),
                length_m: e
                    .result
                    .as_ref()
                    .map_or(f64::NAN, uavmp_paths::PlannedPath::length_m),
            }
        })
        .collect()
}

/// The cost table of `rows` for mission `m`; `Err` names the first row that does not fit
/// the mission (unknown node kind, aircraft index out of range, a feasible edge without a
/// finite cost ≥ 0).
pub fn cost_table<'a>(types: &'a [String], rows: &[EdgeRow]) -> Result<CostTable<'a>, String> {
    let mut out = Vec::with_capacity(rows.len());
    for (k, r) in rows.iter().enumerate() {
        let from = node_of(r.from_kind, r.from_id)
            .ok_or_else(|| format!("edge row {k}: from kind {} is not 0, 1 or 2", r.from_kind))?;
        let to = node_of(r.to_kind, r.to_id)
            .ok_or_else(|| format!("edge row {k}: to kind {} is not 0, 1 or 2", r.to_kind))?;
        let ty = types.get(r.aircraft as usize).ok_or_else(|| {
            format!(
                "edge row {k}: aircraft index {} but the mission has {} types",
                r.aircraft,
                types.len()
            )
        })?;
        let cost = match r.feasible {
            0 => None,
            1 if r.cost_s.is_finite() && r.cost_s >= 0.0 => Some(r.cost_s),
            1 => return Err(format!("edge row {k}: feasible with cost {}", r.cost_s)),
            f => return Err(format!("edge row {k}: feasible flag {f} is not 0 or 1")),
        };
        out.push((from, to, ty.as_str(), cost));
    }
    Ok(CostTable::from_costs(out))
}

fn service_name(assigner: &str) -> Result<ServiceName, BusError> {
    ServiceName::new(&format!("uavmp/graphs/{assigner}"))
        .map_err(|e| BusError::Other(format!("iceoryx2 service name: {e:?}")))
}

type GraphService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<
    ipc::Service,
    [EdgeRow],
    GraphHeader,
>;

fn open_service(node: &Node<ipc::Service>, assigner: &str) -> Result<GraphService, BusError> {
    node.service_builder(&service_name(assigner)?)
        .publish_subscribe::<[EdgeRow]>()
        .user_header::<GraphHeader>()
        // One reader (the assigner), a few writers (edge-cost processes on this host).
        .max_subscribers(1)
        .max_publishers(8)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .open_or_create()
        .map_err(iox)
}

/// The edge-cost end: a publisher per assigner it has written to.
pub struct GraphPublisher {
    node: Node<ipc::Service>,
    publishers:
        HashMap<String, iceoryx2::port::publisher::Publisher<ipc::Service, [EdgeRow], GraphHeader>>,
}

impl GraphPublisher {
    pub fn create(edge_cost: &str) -> Result<Self, BusError> {
        Ok(GraphPublisher {
            node: node(&format!("uavmp-edge-cost-{edge_cost}"))?,
            publishers: HashMap::new(),
        })
    }

    /// Writes `rows` in place into a loaned sample on `assigner`'s service and sends it.
    pub fn send(
        &mut self,
        assigner: &str,
        mut header: GraphHeader,
        rows: &[EdgeRow],
    ) -> Result<(), BusError> {
        if !self.publishers.contains_key(assigner) {
            // Assigners come and go (a restarted one has a new id): keep a few ports only.
            if self.publishers.len() >= 8 {
                self.publishers.clear();
            }
            let service = open_service(&self.node, assigner)?;
            let p = service
                .publisher_builder()
                .initial_max_slice_len(rows.len().max(1024))
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .create()
                .map_err(iox)?;
            self.publishers.insert(assigner.to_string(), p);
        }
        let p = &self.publishers[assigner];
        header.edges = rows.len() as u32;
        let mut sample = p.loan_slice_uninit(rows.len()).map_err(iox)?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_fn(|i| rows[i]);
        let delivered = sample.send().map_err(iox)?;
        if delivered == 0 {
            return Err(BusError::Other(format!(
                "no subscriber on uavmp/graphs/{assigner}"
            )));
        }
        Ok(())
    }
}

/// The assigner end: a subscriber on its own service.
pub struct GraphSubscriber {
    _node: Node<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [EdgeRow], GraphHeader>,
}

impl GraphSubscriber {
    pub fn create(assigner: &str) -> Result<Self, BusError> {
        let node = node(&format!("uavmp-assigner-{assigner}"))?;
        let subscriber = open_service(&node, assigner)?
            .subscriber_builder()
            .create()
            .map_err(iox)?;
        Ok(GraphSubscriber {
            _node: node,
            subscriber,
        })
    }

    /// Calls `read` on the rows of job (mission, nonce) in shared memory, if that sample
    /// has arrived. Samples received before it are dropped: the coordinator asks one
    /// assigner one job at a time, and the edge-cost process sends a job's sample before it
    /// answers, so anything older belongs to a job that was given up.
    pub fn with_graph<T>(
        &self,
        mission_hash: u64,
        nonce: u64,
        read: impl FnOnce(&[EdgeRow]) -> T,
    ) -> Result<Option<T>, BusError> {
        while let Some(sample) = self.subscriber.receive().map_err(iox)? {
            let h = *sample.user_header();
            if (h.mission_hash, h.nonce) != (mission_hash, nonce) {
                continue;
            }
            let rows: &[EdgeRow] = sample.payload();
            if rows.len() != h.edges as usize {
                return Err(BusError::Other(format!(
                    "graph sample of {} rows announces {}",
                    rows.len(),
                    h.edges
                )));
            }
            return Ok(Some(read(rows)));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uavmp_model::{PAPER_MISSION_JSON, parse_mission};

    #[test]
    fn rows_rebuild_the_cost_table_exactly_and_bad_rows_are_named() {
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let edges = uavmp_paths::mission_graph(&m);
        let rows = edge_rows(&m, &edges);
        assert_eq!(rows.len(), edges.len());
        let types = aircraft_types(&m);
        let from_rows = cost_table(&types, &rows).unwrap();
        let direct = CostTable::new(&edges);
        for e in &edges {
            let key = (e.spec.from, e.spec.to, e.spec.aircraft.as_str());
            assert_eq!(
                from_rows.cost(key.0, key.1, key.2).map(f64::to_bits),
                direct.cost(key.0, key.1, key.2).map(f64::to_bits)
            );
        }
        let mut bad = rows.clone();
        bad[3].to_kind = 7;
        assert!(cost_table(&types, &bad).unwrap_err().contains("edge row 3"));
        let mut bad = rows.clone();
        bad[0].aircraft = 9;
        assert!(
            cost_table(&types, &bad)
                .unwrap_err()
                .contains("aircraft index 9")
        );
        let mut bad = rows;
        bad[1].feasible = 1;
        bad[1].cost_s = f64::NAN;
        assert!(cost_table(&types, &bad).unwrap_err().contains("edge row 1"));
    }

    #[test]
    fn a_graph_crosses_shared_memory_in_place() {
        let m = parse_mission("paper", PAPER_MISSION_JSON).unwrap();
        let rows = edge_rows(&m, &uavmp_paths::mission_graph(&m));
        let name = format!("graph-test-{}", std::process::id());
        let sub = GraphSubscriber::create(&name).unwrap();
        let mut publ = GraphPublisher::create(&name).unwrap();
        let h = |nonce| GraphHeader {
            mission_hash: 42,
            nonce,
            edges: 0,
        };
        publ.send(&name, h(1), &rows[..5]).unwrap();
        publ.send(&name, h(2), &rows).unwrap();
        let got = sub.with_graph(42, 2, <[EdgeRow]>::to_vec).unwrap().unwrap();
        assert_eq!(got, rows);
        assert!(sub.with_graph(42, 2, |r| r.len()).unwrap().is_none());
    }
}
