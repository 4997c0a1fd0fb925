//! The same-host carrier: a worker that shares the coordinator's host sends a leg's
//! trajectory (its nodes and its ≤ 1 s samples) as one iceoryx2 publish-subscribe sample
//! whose payload is a slice of `#[repr(C)]` rows, written in place in shared memory by the
//! worker and read in place by the coordinator, on a service per worker
//! (`uavmp/trajectories/<worker id>`). The rest of the leg (statuses, verification and the
//! control history, tens of kB) still travels in the zenoh reply. Protocol: docs/protocol.md.
// `derive(ZeroCopySend)` expands to an `unsafe impl`; the rows are plain f64/u32 records
// with no pointers, which is what that trait asks for.
#![allow(unsafe_code)]

use crate::BusError;
use iceoryx2::prelude::*;
use std::fmt::Write;

/// One time point of a trajectory: t, the 8 states, the 3 controls (SI units, radians).
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("uavmp::TrajRow")]
pub struct TrajRow {
    pub t_s: f64,
    pub state: [f64; 8],
    pub control: [f64; 3],
}

/// Which leg a sample holds: its first `nodes` rows are the LG nodes, the other `samples`
/// rows the resampled trajectory.
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("uavmp::TrajHeader")]
pub struct TrajHeader {
    pub mission_hash: u64,
    pub leg: u32,
    pub attempt: u32,
    pub nodes: u32,
    pub samples: u32,
}

/// A stable 64-bit FNV-1a hash of a mission id (the header has no room for strings).
pub fn mission_hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn service_name(worker: &str) -> Result<ServiceName, BusError> {
    ServiceName::new(&format!("uavmp/trajectories/{worker}"))
        .map_err(|e| BusError::Other(format!("iceoryx2 service name: {e:?}")))
}

pub(crate) fn iox(e: impl std::fmt::Debug) -> BusError {
    BusError::Other(format!("iceoryx2: {e:?}"))
}

/// Removes what dead processes left in shared memory and in iceoryx2's folder; the number
/// of dead nodes cleaned.
pub fn clean_stale_resources() -> usize {
    set_log_level(LogLevel::Error);
    let mut n = 0;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            n += 1;
        }
        CallbackProgression::Continue
    });
    n
}

pub(crate) fn node(name: &str) -> Result<Node<ipc::Service>, BusError> {
    set_log_level(LogLevel::Error);
    let name = NodeName::new(name).map_err(iox)?;
    NodeBuilder::new()
        .name(&name)
        .create::<ipc::Service>()
        .map_err(iox)
}

/// A time series as three column groups (the pipeline's `Series`).
pub struct SeriesRef<'a> {
    pub t_s: &'a [f64],
    pub state: &'a [Vec<f64>],
    pub control: &'a [Vec<f64>],
}

impl SeriesRef<'_> {
    fn row(&self, i: usize) -> TrajRow {
        let mut r = TrajRow {
            t_s: self.t_s[i],
            ..TrajRow::default()
        };
        for (k, v) in self.state[i].iter().take(8).enumerate() {
            r.state[k] = *v;
        }
        for (k, v) in self.control[i].iter().take(3).enumerate() {
            r.control[k] = *v;
        }
        r
    }

    fn well_formed(&self) -> bool {
        self.state.len() == self.t_s.len()
            && self.control.len() == self.t_s.len()
            && self.state.iter().all(|s| s.len() == 8)
            && self.control.iter().all(|c| c.len() == 3)
    }
}

/// The worker's end: one publisher on its own service.
pub struct TrajPublisher {
    _node: Node<ipc::Service>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [TrajRow], TrajHeader>,
}

impl TrajPublisher {
    pub fn create(worker: &str) -> Result<Self, BusError> {
        let node = node(&format!("uavmp-worker-{worker}"))?;
        let service = node
            .service_builder(&service_name(worker)?)
            .publish_subscribe::<[TrajRow]>()
            .user_header::<TrajHeader>()
            .open_or_create()
            .map_err(iox)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(iox)?;
        Ok(TrajPublisher {
            _node: node,
            publisher,
        })
    }

    /// Writes the nodes and samples straight into a loaned shared-memory slice and sends it.
    pub fn send(
        &self,
        mut header: TrajHeader,
        nodes: &SeriesRef<'_>,
        samples: &SeriesRef<'_>,
    ) -> Result<(), BusError> {
        if !nodes.well_formed() || !samples.well_formed() {
            return Err(BusError::Other("a trajectory with ragged columns".into()));
        }
        let (n, m) = (nodes.t_s.len(), samples.t_s.len());
        header.nodes = n as u32;
        header.samples = m as u32;
        let mut sample = self.publisher.loan_slice_uninit(n + m).map_err(iox)?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_fn(|i| {
            if i < n {
                nodes.row(i)
            } else {
                samples.row(i - n)
            }
        });
        sample.send().map_err(iox)?;
        Ok(())
    }
}

/// The coordinator's end for one worker.
pub struct TrajSubscriber {
    _node: Node<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [TrajRow], TrajHeader>,
}

/// The `"nodes"` and `"samples"` members of a leg's JSON, written from the rows in place.
pub struct TrajJson {
    pub nodes: String,
    pub samples: String,
}

fn series_json(rows: &[TrajRow]) -> String {
    // serde_json's f64 formatting, so that the text equals what the worker would have sent.
    let f = |v: f64| serde_json::to_string(&v).expect("f64 encodes");
    let mut s = String::with_capacity(rows.len() * 200);
    s.push_str("{\"t_s\":[");
    for (i, r) in rows.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        s.push_str(&f(r.t_s));
    }
    for (key, width) in [("state", 8usize), ("control", 3)] {
        let _ = write!(s, "],\"{key}\":[");
        for (i, r) in rows.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push('[');
            let vals: &[f64] = if width == 8 { &r.state } else { &r.control };
            for (k, v) in vals.iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                s.push_str(&f(*v));
            }
            s.push(']');
        }
    }
    s.push_str("]}");
    s
}

impl TrajSubscriber {
    pub fn create(worker: &str, coordinator: &str) -> Result<Self, BusError> {
        let node = node(&format!("uavmp-coordinator-{coordinator}-{worker}"))?;
        let service = node
            .service_builder(&service_name(worker)?)
            .publish_subscribe::<[TrajRow]>()
            .user_header::<TrajHeader>()
            .open_or_create()
            .map_err(iox)?;
        let subscriber = service.subscriber_builder().create().map_err(iox)?;
        Ok(TrajSubscriber {
            _node: node,
            subscriber,
        })
    }

    /// The trajectory of (mission, leg, attempt) if it has arrived; other samples are
    /// dropped (stale attempts). `Err` for a sample that names the leg but does not fit.
    pub fn take(
        &self,
        mission_hash: u64,
        leg: u32,
        attempt: u32,
    ) -> Result<Option<TrajJson>, BusError> {
        while let Some(sample) = self.subscriber.receive().map_err(iox)? {
            let h = *sample.user_header();
            if (h.mission_hash, h.leg, h.attempt) != (mission_hash, leg, attempt) {
                continue;
            }
            let rows: &[TrajRow] = sample.payload();
            let n = h.nodes as usize;
            if n + h.samples as usize != rows.len() {
                return Err(BusError::Other(format!(
                    "trajectory sample of {} rows announces {} + {}",
                    rows.len(),
                    h.nodes,
                    h.samples
                )));
            }
            return Ok(Some(TrajJson {
                nodes: series_json(&rows[..n]),
                samples: series_json(&rows[n..]),
            }));
        }
        Ok(None)
    }
}

/// The placeholder the worker leaves in a leg's JSON for a series sent through iceoryx2.
pub const EMPTY_SERIES: &str = "{\"t_s\":[],\"state\":[],\"control\":[]}";

/// Puts the series back into a leg's JSON where the worker left them empty.
pub fn splice(leg_json: &str, t: &TrajJson) -> Result<String, BusError> {
    let mut out = leg_json.to_string();
    for (key, body) in [("nodes", &t.nodes), ("samples", &t.samples)] {
        let hole = format!("\"{key}\":{EMPTY_SERIES}");
        if out.matches(&hole).count() != 1 {
            return Err(BusError::Other(format!(
                "the leg has no single empty {key}"
            )));
        }
        out = out.replacen(&hole, &format!("\"{key}\":{body}"), 1);
    }
    Ok(out)
}

/// This host's id: /etc/machine-id, else the host name.
pub fn host_id() -> String {
    for f in ["/etc/machine-id", "/etc/hostname"] {
        if let Ok(s) = std::fs::read_to_string(f) {
            let s = s.trim();
            if !s.is_empty() {
                return s.to_string();
            }
        }
    }
    "unknown-host".into()
}
