//! Crash-safe storage of missions and results: one folder per mission, every file written
//! to a temporary name, synced, then renamed into place (and the folder synced), so that a
//! file either exists whole or not at all. Layout:
//! `missions/<id>/{client, idempotency-key, mission.json, plan.json, attempts.json, legs/<k>.json,
//! result.json, failed.txt}`.

use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use uavmp_pipeline::MissionResult;

/// A leg of a stored plan: the wire form the assigner sends.
pub use uavmp_bus::WireLeg as StoredLeg;

/// Stages 1–2 of an accepted mission: the result document without its legs, and the legs.
/// In the closed loop, the head is the current round's and `legs` holds every round's legs
/// one after the other, so that a leg's number never comes back in a later round.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StoredPlan {
    pub head: MissionResult<Box<RawValue>>,
    pub legs: Vec<StoredLeg>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<StoredRefine>,
}

/// The closed loop of a mission with `refine_rounds` (`refine.rs` of this crate).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StoredRefine {
    pub rounds_max: u32,
    /// The round whose legs are flown now (0-based); it is closed once `history` has it.
    pub current: u32,
    /// Its first leg in `StoredPlan::legs`.
    pub round_start: u32,
    /// Every edge flown so far, with the leg that flew it.
    pub flown: Vec<FlownLeg>,
    pub history: Vec<StoredRound>,
    /// Set when planning a round found no assignment without a failed edge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FlownLeg {
    pub edge: uavmp_bus::FlownEdge,
    pub leg: u32,
}

/// A closed round: its summary, its legs (`start`, count) and its stage-2 assignment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StoredRound {
    pub summary: uavmp_pipeline::refine::RefineRound,
    pub start: u32,
    pub legs: u32,
    pub assignment: uavmp_assign::SolutionOutput,
}

pub struct Store {
    root: PathBuf,
}

/// Creates `dir` and its missing ancestors, each made durable by syncing its parent.
fn create_dirs_durably(dir: &Path) -> std::io::Result<()> {
    let mut missing = Vec::new();
    let mut d = dir;
    while !d.exists() {
        missing.push(d.to_path_buf());
        match d.parent() {
            Some(p) => d = p,
            None => break,
        }
    }
    fs::create_dir_all(dir)?;
    for m in missing.iter().rev() {
        if let Some(p) = m.parent() {
            File::open(p)?.sync_all()?;
        }
    }
    Ok(())
}

/// Writes a file so that a crash leaves the old or the new content, never a part: a
/// temporary file of a name no other writer uses (pid and a counter), synced, renamed over,
/// and the folder synced.
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path.parent().expect("store files live in folders");
    create_dirs_durably(dir)?;
    let n = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.{}-{n}.tmp",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("file"),
        std::process::id()
    ));
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path)?;
    File::open(dir)?.sync_all()
}

impl Store {
    pub fn open(root: &Path) -> std::io::Result<Store> {
        fs::create_dir_all(root.join("missions"))?;
        Ok(Store { root: root.into() })
    }

    fn dir(&self, id: &str) -> PathBuf {
        self.root.join("missions").join(id)
    }

    pub fn put_mission(&self, id: &str, text: &str) -> std::io::Result<()> {
        write_atomic(&self.dir(id).join("mission.json"), text.as_bytes())
    }

    /// The client's idempotency key of a mission, stored before the mission itself so that
    /// a stored mission always has its key.
    pub fn put_key(&self, id: &str, key: &str) -> std::io::Result<()> {
        write_atomic(&self.dir(id).join("idempotency-key"), key.as_bytes())
    }

    /// The client that submitted a mission, stored before the mission itself.
    pub fn put_client(&self, id: &str, client: &str) -> std::io::Result<()> {
        write_atomic(&self.dir(id).join("client"), client.as_bytes())
    }

    /// The submitting client, if it is stored and a valid name.
    pub fn client(&self, id: &str) -> Option<String> {
        fs::read_to_string(self.dir(id).join("client"))
            .ok()
            .filter(|c| uavmp_bus::keys::valid_id(c))
    }

    pub fn key(&self, id: &str) -> Option<String> {
        fs::read_to_string(self.dir(id).join("idempotency-key")).ok()
    }

    /// How often each leg was dispatched (so that a restart does not give a leg that kills
    /// workers a fresh set of attempts).
    pub fn put_attempts(
        &self,
        id: &str,
        attempts: &std::collections::HashMap<u32, u32>,
    ) -> std::io::Result<()> {
        let text = serde_json::to_vec(attempts).map_err(std::io::Error::other)?;
        write_atomic(&self.dir(id).join("attempts.json"), &text)
    }

    pub fn attempts(&self, id: &str) -> std::collections::HashMap<u32, u32> {
        fs::read_to_string(self.dir(id).join("attempts.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default()
    }

    pub fn put_plan(&self, id: &str, plan: &StoredPlan) -> std::io::Result<()> {
        let text = serde_json::to_vec(plan).map_err(std::io::Error::other)?;
        write_atomic(&self.dir(id).join("plan.json"), &text)
    }

    /// Stores a leg unless it is stored already; `true` if this call stored it.
    pub fn put_leg(&self, id: &str, leg: u32, json: &str) -> std::io::Result<bool> {
        let path = self.dir(id).join("legs").join(format!("{leg}.json"));
        if path.exists() {
            return Ok(false);
        }
        write_atomic(&path, json.as_bytes())?;
        Ok(true)
    }

    pub fn put_result(&self, id: &str, json: &[u8]) -> std::io::Result<()> {
        write_atomic(&self.dir(id).join("result.json"), json)
    }

    pub fn put_failed(&self, id: &str, reason: &str) -> std::io::Result<()> {
        write_atomic(&self.dir(id).join("failed.txt"), reason.as_bytes())
    }

    pub fn mission_ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = fs::read_dir(self.root.join("missions"))
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.path().join("mission.json").exists())
            .filter_map(|e| e.file_name().into_string().ok())
            .collect();
        ids.sort();
        ids
    }

    pub fn mission(&self, id: &str) -> Option<String> {
        fs::read_to_string(self.dir(id).join("mission.json")).ok()
    }

    pub fn plan(&self, id: &str) -> Option<StoredPlan> {
        let text = fs::read_to_string(self.dir(id).join("plan.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    pub fn legs_done(&self, id: &str) -> Vec<u32> {
        let mut v: Vec<u32> = fs::read_dir(self.dir(id).join("legs"))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.strip_suffix(".json")?.parse().ok())
            .collect();
        v.sort();
        v
    }

    pub fn leg(&self, id: &str, leg: u32) -> Option<String> {
        fs::read_to_string(self.dir(id).join("legs").join(format!("{leg}.json"))).ok()
    }

    pub fn result(&self, id: &str) -> Option<Vec<u8>> {
        fs::read(self.dir(id).join("result.json")).ok()
    }

    pub fn failed(&self, id: &str) -> Option<String> {
        fs::read_to_string(self.dir(id).join("failed.txt")).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_leg_is_stored_once() {
        let dir = std::env::temp_dir().join(format!("uavmp-store-{}", std::process::id()));
        let s = Store::open(&dir).unwrap();
        s.put_mission("m1", "{}").unwrap();
        assert!(s.put_leg("m1", 0, "{\"a\":1}").unwrap());
        assert!(!s.put_leg("m1", 0, "{\"a\":2}").unwrap());
        assert_eq!(s.leg("m1", 0).unwrap(), "{\"a\":1}");
        assert_eq!(s.legs_done("m1"), vec![0]);
        assert_eq!(s.mission_ids(), vec!["m1".to_string()]);
        fs::remove_dir_all(dir).unwrap();
    }
}
