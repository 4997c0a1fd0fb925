//! Key expressions of the uavmp stack (docs/protocol.md). Mission, worker and client names
//! are single key chunks: [`valid_id`] refuses anything zenoh would read as a wildcard or a
//! separator.
//!
//! The front door is one namespace per client, `uavmp/clients/<client>/…`: under access
//! control a client's certificate lets it reach only its own namespace (docs/deploy.md), so
//! the client named in a key is the one who asks, and its missions, their status, results
//! and events are its own.

/// Everything under the front door (one queryable serves submit, status and result).
pub const FRONT_DOOR_ALL: &str = "uavmp/clients/**";
/// The client of a stack without access control that names none (`--client`).
pub const ANONYMOUS: &str = "anonymous";
/// Liveliness tokens of the workers: `uavmp/workers/<worker id>`.
pub const WORKERS_ALL: &str = "uavmp/workers/*";
/// Coordinator counters (`{"rejected_internal", "rejected_submissions", ...}`).
pub const COORDINATOR_STATS: &str = "uavmp/coordinator/stats";

/// A client's namespace, `uavmp/clients/<client>/**` (what its access control allows).
pub fn client_all(client: &str) -> String {
    format!("uavmp/clients/{client}/**")
}
/// Front door: `get` with a mission file as payload answers `{"mission_id"}` or `{"error"}`.
pub fn submit(client: &str) -> String {
    format!("uavmp/clients/{client}/submit")
}
pub fn status(client: &str, mission_id: &str) -> String {
    format!("uavmp/clients/{client}/missions/{mission_id}/status")
}
pub fn result(client: &str, mission_id: &str) -> String {
    format!("uavmp/clients/{client}/missions/{mission_id}/result")
}
pub fn events(client: &str, mission_id: &str) -> String {
    format!("uavmp/clients/{client}/missions/{mission_id}/events")
}
/// Liveliness token of a worker.
pub fn worker(worker_id: &str) -> String {
    format!("uavmp/workers/{worker_id}")
}
/// Queryable of a worker that takes one leg job per query (bincode [`crate::LegJob`] in,
/// bincode [`crate::LegReply`] out).
pub fn worker_jobs(worker_id: &str) -> String {
    format!("uavmp/jobs/{worker_id}")
}

/// The stage services: `edge-cost` (stage 1) and `assigner` (stage 2). Each announces a
/// liveliness token `uavmp/<kind>/<host id>/<id>` (so the coordinator knows which pairs
/// share a host, hence shared memory) and takes one job per query on
/// `uavmp/jobs/<kind>/<id>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    EdgeCost,
    Assigner,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::EdgeCost => "edge-cost",
            Stage::Assigner => "assigner",
        }
    }
    /// Liveliness tokens of every process of this kind.
    pub fn all(self) -> String {
        format!("uavmp/{}/*/*", self.name())
    }
    pub fn token(self, host: &str, id: &str) -> String {
        format!("uavmp/{}/{host}/{id}", self.name())
    }
    pub fn jobs(self, id: &str) -> String {
        format!("uavmp/jobs/{}/{id}", self.name())
    }
    /// (host id, id) of a liveliness key of this kind.
    pub fn of(self, key: &str) -> Option<(&str, &str)> {
        let rest = key.strip_prefix("uavmp/")?.strip_prefix(self.name())?;
        let (host, id) = rest.strip_prefix('/')?.split_once('/')?;
        (valid_id(host) && valid_id(id)).then_some((host, id))
    }
}

/// What a query on the front door asks for, and which client asks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrontDoor<'a> {
    Submit {
        client: &'a str,
    },
    Status {
        client: &'a str,
        id: &'a str,
    },
    Result {
        client: &'a str,
        id: &'a str,
    },
    /// A key under the front door that names nothing.
    Unknown,
}

pub fn front_door(key: &str) -> FrontDoor<'_> {
    let Some((client, rest)) = key
        .strip_prefix("uavmp/clients/")
        .and_then(|r| r.split_once('/'))
    else {
        return FrontDoor::Unknown;
    };
    if !valid_id(client) {
        return FrontDoor::Unknown;
    }
    if rest == "submit" {
        return FrontDoor::Submit { client };
    }
    let Some(rest) = rest.strip_prefix("missions/") else {
        return FrontDoor::Unknown;
    };
    match rest.split_once('/') {
        Some((id, "status")) if valid_id(id) => FrontDoor::Status { client, id },
        Some((id, "result")) if valid_id(id) => FrontDoor::Result { client, id },
        _ => FrontDoor::Unknown,
    }
}

/// The worker id of a liveliness key `uavmp/workers/<id>`.
pub fn worker_of(key: &str) -> Option<&str> {
    key.strip_prefix("uavmp/workers/").filter(|id| valid_id(id))
}

/// 1–64 characters of `[A-Za-z0-9_.-]`.
pub fn valid_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 64
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.')
}

/// An idempotency key of a submission (the submit query's attachment): 1-128 of
/// A-Z a-z 0-9 _ . - :.
pub fn valid_idempotency_key(k: &str) -> bool {
    !k.is_empty()
        && k.len() <= 128
        && k.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-.:".contains(&b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_door_keys_are_told_apart() {
        assert_eq!(
            front_door(&submit("ann")),
            FrontDoor::Submit { client: "ann" }
        );
        assert_eq!(
            front_door(&status("ann", "m1")),
            FrontDoor::Status {
                client: "ann",
                id: "m1"
            }
        );
        assert_eq!(
            front_door(&result("b_2", "m-2.x")),
            FrontDoor::Result {
                client: "b_2",
                id: "m-2.x"
            }
        );
        for bad in [
            "uavmp/clients/ann/missions/m1/other",
            "uavmp/clients/ann/missions/*/status",
            "uavmp/clients/*/submit",
            "uavmp/clients/**/submit",
            "uavmp/clients/ann/missions/a/b/status",
            "uavmp/clients/ann/status",
            "uavmp/clients/submit",
            "uavmp/missions/submit",
        ] {
            assert_eq!(front_door(bad), FrontDoor::Unknown, "{bad}");
        }
        assert!(client_all("ann").starts_with("uavmp/clients/ann/"));
        assert_eq!(worker_of(&worker("w1")), Some("w1"));
        assert_eq!(worker_of("uavmp/workers/**"), None);
        let t = Stage::Assigner.token("h1", "a-2");
        assert_eq!(Stage::Assigner.of(&t), Some(("h1", "a-2")));
        assert_eq!(Stage::EdgeCost.of(&t), None);
        assert_eq!(Stage::Assigner.of("uavmp/assigner/h1/a/b"), None);
    }
}
