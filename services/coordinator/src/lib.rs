//! The coordinator: the zenoh front door (submit, status, result, events), the mission state
//! machine, dispatch of GPM legs to live workers with re-dispatch when a worker dies or times
//! out, and crash-safe storage from which it resumes accepted missions after a restart.
//! Stages 1 and 2 run on the `edge-cost` and `assigner` processes (`stages`).
//! Protocol: docs/protocol.md.

mod front_door;
mod missions;
mod queue;
mod refine;
mod stages;
pub mod store;
mod workers;

use front_door::json;
use workers::{MAX_TOKENS, Quarantine};

use serde_json::value::RawValue;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::time::{Duration, Instant};
use store::{Store, StoredPlan};
use uavmp_bus::local::{self, TrajSubscriber};
use uavmp_bus::{
    BusError, Event, LegJob, LegReply, StatusReply, SubmitReply, ZenohArgs, decode, encode,
    error_json, keys, net,
};
use uavmp_model::validate::MAX_FILE_BYTES as MAX_FILE_BYTES_FRONT_DOOR;
use uavmp_model::{Mission, parse_mission};
use uavmp_pipeline::{MissionResult, PlanOptions, PlannedLeg, Timings, check_received_leg};
use zenoh::Wait;

pub struct Options {
    pub state_dir: PathBuf,
    pub zenoh: ZenohArgs,
    /// A leg not answered within this time is dispatched again.
    pub leg_timeout: Duration,
    /// Attempts of one leg before its mission fails.
    pub max_attempts: u32,
    pub plan: PlanOptions,
    pub guess_name: String,
    /// This host's id; workers with the same id send trajectories through iceoryx2.
    pub host_id: String,
    /// The most workers served at once (each has a thread and an iceoryx2 port).
    pub max_workers: usize,
    /// The most missions planning or running at once; submissions beyond are refused as busy.
    pub max_missions: usize,
    /// The most bytes of mission text planning or running at once.
    pub max_inflight_bytes: usize,
    /// The most missions of one client planning or running at once.
    pub max_missions_per_client: usize,
}

#[derive(Debug, Clone, PartialEq)]
enum State {
    Planning,
    Running,
    Done,
    Failed(String),
}

impl State {
    fn name(&self) -> &'static str {
        match self {
            State::Planning => "planning",
            State::Running => "running",
            State::Done => "done",
            State::Failed(_) => "failed",
        }
    }
}

struct Entry {
    /// The client that submitted it: the only one its status, result and events are for.
    client: String,
    state: State,
    text: Arc<String>,
    plan: Option<Arc<StoredPlan>>,
    done: BTreeSet<u32>,
    attempts: HashMap<u32, u32>,
    /// Workers that refused a leg (bad job, solver panic) and why.
    refusals: HashMap<u32, Vec<(String, String)>>,
    /// The mission parsed from `text`, once, for the checks of its legs.
    parsed: Option<Arc<uavmp_model::Mission>>,
    started: Instant,
}

impl Entry {
    fn legs_total(&self) -> usize {
        self.plan.as_ref().map_or(0, |p| p.legs.len())
    }
}

struct Coordinator {
    session: zenoh::Session,
    store: Store,
    opts: Options,
    missions: Mutex<HashMap<String, Entry>>,
    queue: Mutex<queue::LegQueue>,
    queue_cv: Condvar,
    workers: Mutex<HashMap<String, Arc<AtomicBool>>>,
    planner: Mutex<mpsc::Sender<String>>,
    /// Missions whose planning waits for stage processes (told once).
    waiting: Mutex<HashSet<String>>,
    rejected_internal: AtomicU64,
    /// Replies refused because the coordinator's own check of the leg failed.
    refused_by_check: AtomicU64,
    rejected_submissions: AtomicU64,
    /// Workers taken off the queue for a bad reply, and when they may come back.
    quarantine: Mutex<HashMap<String, Quarantine>>,
    /// Worker tokens seen alive (at most [`MAX_TOKENS`]).
    tokens: Mutex<HashSet<String>>,
    workers_refused: AtomicU64,
    /// (client, idempotency key) → mission id.
    keys: Mutex<HashMap<(String, String), String>>,
    submitting: Mutex<()>,
}

/// Runs the coordinator until the process is stopped.
pub fn run(opts: Options) -> Result<(), BusError> {
    let store = Store::open(&opts.state_dir)
        .map_err(|e| BusError::Other(format!("{}: {e}", opts.state_dir.display())))?;
    let cleaned = local::clean_stale_resources();
    if cleaned > 0 {
        tracing::info!("coordinator: removed the iceoryx2 resources of {cleaned} dead processes");
    }
    let session = net::open_session(&opts.zenoh, Duration::from_secs(10))?;
    let (tx, rx) = mpsc::channel::<String>();
    let c = Arc::new(Coordinator {
        session,
        store,
        opts,
        missions: Mutex::new(HashMap::new()),
        queue: Mutex::new(queue::LegQueue::default()),
        queue_cv: Condvar::new(),
        workers: Mutex::new(HashMap::new()),
        planner: Mutex::new(tx),
        waiting: Mutex::new(HashSet::new()),
        rejected_internal: AtomicU64::new(0),
        refused_by_check: AtomicU64::new(0),
        rejected_submissions: AtomicU64::new(0),
        keys: Mutex::new(HashMap::new()),
        quarantine: Mutex::new(HashMap::new()),
        tokens: Mutex::new(HashSet::new()),
        workers_refused: AtomicU64::new(0),
        submitting: Mutex::new(()),
    });
    // Declare the front door first so that clients are served while missions resume.
    let front = c
        .session
        .declare_queryable(keys::FRONT_DOOR_ALL)
        .wait()
        .map_err(BusError::zenoh)?;
    let stats = c
        .session
        .declare_queryable(keys::COORDINATOR_STATS)
        .wait()
        .map_err(BusError::zenoh)?;
    c.recover();
    {
        let c = c.clone();
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                c.admit_waiting();
            }
        });
    }
    {
        let c = c.clone();
        std::thread::spawn(move || {
            while let Ok(id) = rx.recv() {
                c.plan(&id);
            }
        });
    }
    {
        let c = c.clone();
        let live = c
            .session
            .liveliness()
            .declare_subscriber(keys::WORKERS_ALL)
            .history(true)
            .wait()
            .map_err(BusError::zenoh)?;
        std::thread::spawn(move || {
            while let Ok(s) = live.recv() {
                let Some(w) = keys::worker_of(s.key_expr().as_str()) else {
                    c.rejected_internal.fetch_add(1, Ordering::Relaxed);
                    continue;
                };
                match s.kind() {
                    zenoh::sample::SampleKind::Put => {
                        if c.tokens.lock().unwrap().len() < MAX_TOKENS {
                            c.tokens.lock().unwrap().insert(w.to_string());
                        }
                        c.worker_up(w)
                    }
                    zenoh::sample::SampleKind::Delete => {
                        c.tokens.lock().unwrap().remove(w);
                        c.worker_down(w)
                    }
                }
            }
        });
    }
    {
        let c = c.clone();
        std::thread::spawn(move || {
            while let Ok(q) = stats.recv() {
                let workers: Vec<String> = c.workers.lock().unwrap().keys().cloned().collect();
                let body = serde_json::json!({
                    "rejected_internal": c.rejected_internal.load(Ordering::Relaxed),
                    "legs_refused_by_check": c.refused_by_check.load(Ordering::Relaxed),
                    "workers_refused": c.workers_refused.load(Ordering::Relaxed),
                    "workers_in_quarantine": c.quarantine.lock().unwrap().values().filter(|q| q.until > Instant::now()).count(),
                    "rejected_submissions": c.rejected_submissions.load(Ordering::Relaxed),
                    "workers": workers,
                    "missions": c.missions.lock().unwrap().len(),
                    "legs_queued": c.queue.lock().unwrap().len(),
                });
                let _ = q.reply(q.key_expr().clone(), body.to_string()).wait();
            }
        });
    }
    tracing::info!("coordinator ready: front door on {}", keys::FRONT_DOOR_ALL);
    while let Ok(q) = front.recv() {
        let payload = net::bytes_of(q.payload());
        let key = q.attachment().map(|a| a.to_bytes().into_owned());
        let answer = c.front_door(q.key_expr().as_str(), &payload, key.as_deref());
        if let Err(e) = q.reply(q.key_expr().clone(), answer).wait() {
            tracing::warn!("coordinator: cannot reply: {e}");
        }
    }
    Ok(())
}
