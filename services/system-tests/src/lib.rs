//! Harness of the multi-process tests: finds (or builds) the real binaries, starts a
//! coordinator and workers on a free loopback port with their own state folder and logs,
//! talks to the front door as any zenoh client would, and stops every process it started.
//! Every wait has a timeout; nothing asserts on wall-clock speed.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Once;
use std::time::{Duration, Instant};
use uavmp_bus::{ZenohArgs, keys, net};

/// `target/<profile>/`, where the workspace's binaries are.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its path");
    let mut dir = exe.parent().expect("deps/").to_path_buf();
    if dir.ends_with("deps") {
        dir.pop();
    }
    dir
}

static BUILD: Once = Once::new();

/// The path of a workspace binary; built once (release) if a test run did not build it.
/// Only a missing binary is built: the README's test command builds every service's
/// binary because each service package has a test of its own (tests/args.rs), so a
/// binary left from an earlier build is never run stale by it; `cargo test -p
/// uavmp-system-tests` alone can still meet one.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    BUILD.call_once(|| {
        let missing = [
            "coordinator",
            "edge-cost",
            "assigner",
            "gpm-worker",
            "uavmp",
        ]
        .iter()
        .any(|b| !bin_dir().join(b).exists());
        if missing {
            let status = Command::new(env!("CARGO"))
                .args([
                    "build",
                    "--release",
                    "-p",
                    "uavmp-coordinator",
                    "-p",
                    "uavmp-edge-cost",
                    "-p",
                    "uavmp-assigner",
                    "-p",
                    "uavmp-gpm-worker",
                    "-p",
                    "uavmp-cli",
                ])
                .status()
                .expect("cargo runs");
            assert!(status.success(), "building the binaries failed");
        }
    });
    p
}

/// The 2-UAV, 2-target mission of the tests (4 legs, seconds of GPM).
pub fn tiny_mission() -> PathBuf {
    repo_root().join("services/system-tests/data/tiny-2uav-2tgt.json")
}

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A fresh folder under the system temp directory.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uavmp-st-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A process of the stack, its log file, killed when dropped.
pub struct Proc {
    pub child: Child,
    pub log: PathBuf,
}

impl Proc {
    pub fn spawn(cmd: &mut Command, log: PathBuf) -> Proc {
        let f = std::fs::File::create(&log).unwrap();
        let child = cmd
            .stdin(Stdio::null())
            .stdout(f.try_clone().unwrap())
            .stderr(f)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}"));
        Proc { child, log }
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits until the log holds `needle`; false on timeout or if the process exited.
    pub fn wait_for(&mut self, needle: &str, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            if self.log_text().contains(needle) {
                return true;
            }
            if let Ok(Some(_)) = self.child.try_wait() {
                return self.log_text().contains(needle);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }

    /// SIGSTOP: the process keeps its sockets open but does nothing, so a job sent to it
    /// stays unanswered — until it is killed or [`Proc::resume`]d, or until zenoh's lease
    /// (10 s) ends its session (`kill` the command: the workspace has no `unsafe`, and std
    /// can only send SIGKILL).
    pub fn freeze(&mut self) {
        self.signal("-STOP");
    }

    /// SIGCONT after [`Proc::freeze`].
    pub fn resume(&mut self) {
        self.signal("-CONT");
    }

    fn signal(&mut self, sig: &str) {
        let ok = Command::new("kill")
            .arg(sig)
            .arg(self.child.id().to_string())
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill {sig} {} failed", self.child.id());
    }

    /// SIGKILL, then reap.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A coordinator, its stage processes (edge-cost, assigner) and its workers on one
/// loopback port.
pub struct Stack {
    pub dir: PathBuf,
    pub port: u16,
    pub coordinator: Option<Proc>,
    /// The edge-cost and assigner processes, started with the first coordinator.
    pub stages: Vec<Proc>,
    /// Extra assigner arguments (`--host-id elsewhere`, say: the graph then goes by zenoh).
    pub assigner_args: Vec<String>,
    pub workers: Vec<Proc>,
    /// Extra endpoints the coordinator listens on (a namespace's address, say).
    pub extra_listen: Vec<String>,
    /// Extra coordinator arguments (`--leg-timeout-s 2`, say).
    pub coordinator_args: Vec<String>,
}

impl Stack {
    pub fn endpoint(&self) -> String {
        format!("tcp/127.0.0.1:{}", self.port)
    }

    pub fn new(name: &str) -> Stack {
        Stack {
            dir: scratch(name),
            port: free_port(),
            coordinator: None,
            stages: Vec::new(),
            assigner_args: Vec::new(),
            workers: Vec::new(),
            extra_listen: Vec::new(),
            coordinator_args: Vec::new(),
        }
    }

    /// Starts (or restarts) the coordinator and waits until its front door is up.
    pub fn start_coordinator(&mut self) {
        let n = std::fs::read_dir(&self.dir).map_or(0, |d| d.count());
        let mut cmd = Command::new(bin("coordinator"));
        cmd.arg("--state-dir")
            .arg(self.dir.join("state"))
            .args(["--listen", &self.endpoint()]);
        for l in &self.extra_listen {
            cmd.args(["--listen", l]);
        }
        if !self.extra_listen.is_empty() {
            // The test's own network namespaces: plain TCP beyond loopback on purpose.
            cmd.arg("--insecure");
        }
        cmd.args(&self.coordinator_args);
        let mut p = Proc::spawn(&mut cmd, self.dir.join(format!("coordinator-{n}.log")));
        assert!(
            p.wait_for("coordinator ready", Duration::from_secs(60)),
            "the coordinator did not start:\n{}",
            p.log_text()
        );
        self.coordinator = Some(p);
        if self.stages.is_empty() {
            for name in ["edge-cost", "assigner"] {
                // Ids unique per stack: iceoryx2 services are host-wide.
                let id = format!("{name}-{}", self.port);
                let mut cmd = Command::new(bin(name));
                cmd.args(["--id", &id, "--connect", &self.endpoint()]);
                if name == "assigner" {
                    cmd.args(&self.assigner_args);
                }
                let mut p = Proc::spawn(&mut cmd, self.dir.join(format!("{name}.log")));
                assert!(
                    p.wait_for(&format!("{name} {id} ready"), Duration::from_secs(60)),
                    "{name} did not start:\n{}",
                    p.log_text()
                );
                self.stages.push(p);
            }
        }
    }

    pub fn start_worker(&mut self, id: &str) {
        let mut cmd = Command::new(bin("gpm-worker"));
        cmd.args(["--id", id, "--connect", &self.endpoint()]);
        self.start_worker_cmd(id, cmd);
    }

    /// Starts a worker from `cmd` and waits until the coordinator has seen it.
    pub fn start_worker_cmd(&mut self, id: &str, mut cmd: Command) {
        let p = Proc::spawn(&mut cmd, self.dir.join(format!("worker-{id}.log")));
        self.workers.push(p);
        let needle = format!("worker {id} is up");
        let c = self.coordinator.as_mut().expect("a coordinator first");
        assert!(
            c.wait_for(&needle, Duration::from_secs(60)),
            "the coordinator never saw worker {id}:\n{}\n--- worker log:\n{}",
            c.log_text(),
            self.workers.last().unwrap().log_text()
        );
    }

    /// Waits until the coordinator has handed leg `leg` of mission `id` to a worker: it
    /// stores the leg's attempt count right before it sends the job. False on timeout.
    pub fn wait_dispatched(&self, id: &str, leg: u32, timeout: Duration) -> bool {
        let file = self
            .dir
            .join("state/missions")
            .join(id)
            .join("attempts.json");
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            let attempts: Option<std::collections::HashMap<String, u32>> = std::fs::read(&file)
                .ok()
                .and_then(|b| serde_json::from_slice(&b).ok());
            if attempts.is_some_and(|a| a.get(&leg.to_string()).is_some_and(|&n| n > 0)) {
                // the query leaves within microseconds of the write
                std::thread::sleep(Duration::from_millis(100));
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        false
    }

    pub fn worker(&mut self, id: &str) -> &mut Proc {
        let name = format!("worker-{id}.log");
        self.workers
            .iter_mut()
            .find(|w| w.log.ends_with(&name))
            .expect("a worker of that id")
    }

    pub fn client(&self) -> zenoh::Session {
        net::open_session(
            &ZenohArgs {
                connect: vec![self.endpoint()],
                mode: Some("client".into()),
                ..ZenohArgs::default()
            },
            Duration::from_secs(10),
        )
        .expect("a client session")
    }

    /// `uavmp ARGS --connect <this stack>`.
    pub fn uavmp(&self, args: &[&str]) -> std::process::Output {
        Command::new(bin("uavmp"))
            .args(args)
            .args(["--connect", &self.endpoint()])
            .output()
            .expect("uavmp runs")
    }

    /// `uavmp submit MISSION --wait --out OUT ARGS` against this stack; its stdout and the
    /// result.json it wrote.
    pub fn submit_and_wait(&self, mission: &Path, out: &Path, args: &[&str]) -> (String, Value) {
        let mut all = vec![
            "submit",
            mission.to_str().unwrap(),
            "--wait",
            "--out",
            out.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        let o = self.uavmp(&all);
        assert!(
            o.status.success(),
            "submit --wait failed: {}\n{}",
            String::from_utf8_lossy(&o.stderr),
            self.logs()
        );
        let r = serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap())
            .unwrap();
        (String::from_utf8_lossy(&o.stdout).into_owned(), r)
    }

    /// Submits the 2-UAV, 2-target test mission through the front door and waits until it
    /// is done with all 4 legs; its id.
    pub fn fly_tiny_mission(&self) -> String {
        let s = self.client();
        let text = std::fs::read(tiny_mission()).expect("the test mission");
        let id = submit(&s, &text)["mission_id"]
            .as_str()
            .expect("accepted")
            .to_string();
        let stt = wait_done(&s, &id, Duration::from_secs(300));
        assert_eq!(stt["state"], "done", "{stt}\n{}", self.logs());
        assert_eq!(leg_keys(&result(&s, &id)).len(), 4);
        id
    }

    pub fn logs(&self) -> String {
        let mut s = String::new();
        if let Some(c) = &self.coordinator {
            s += &format!("--- {}\n{}", c.log.display(), c.log_text());
        }
        for w in self.stages.iter().chain(&self.workers) {
            s += &format!("--- {}\n{}", w.log.display(), w.log_text());
        }
        s
    }
}

impl Drop for Stack {
    /// Stops the processes, then removes the scratch folder unless the test failed (its
    /// logs are then kept for reading).
    fn drop(&mut self) {
        if let Some(c) = self.coordinator.as_mut() {
            c.kill();
        }
        for w in self.stages.iter_mut().chain(&mut self.workers) {
            w.kill();
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// A fake worker in the test's own session: the queryable its jobs arrive on and the
/// liveliness token that makes the coordinator serve it (both live while held).
pub fn fake_worker(
    s: &zenoh::Session,
    id: &str,
) -> (
    zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>,
    zenoh::liveliness::LivelinessToken,
) {
    use zenoh::Wait;
    let q = s.declare_queryable(keys::worker_jobs(id)).wait().unwrap();
    let t = s
        .liveliness()
        .declare_token(keys::worker(id))
        .wait()
        .unwrap();
    (q, t)
}

/// One JSON answer on `key` (retried while no queryable answers, up to `timeout`).
pub fn ask(s: &zenoh::Session, key: &str, payload: Vec<u8>, timeout: Duration) -> Value {
    let t0 = Instant::now();
    loop {
        let remaining = timeout
            .saturating_sub(t0.elapsed())
            .max(Duration::from_millis(100));
        match net::get_once(
            s,
            key,
            payload.clone(),
            remaining.min(Duration::from_secs(10)),
        ) {
            Ok(Some(r)) => {
                let bytes = r.unwrap_or_else(|e| e);
                return serde_json::from_slice(&bytes)
                    .unwrap_or_else(|e| panic!("answer on {key} is not JSON ({e}): {bytes:?}"));
            }
            _ if t0.elapsed() < timeout => std::thread::sleep(Duration::from_millis(100)),
            other => panic!("no answer on {key} within {timeout:?}: {other:?}"),
        }
    }
}

/// The client name the tests submit as: the common name of the certificate `uavmp certs`
/// makes for a client, so that the same helpers work under access control.
pub const CLIENT: &str = "client";

/// Submits a mission file's text as [`CLIENT`]; the `{"mission_id"}` or `{"error"}` answer.
pub fn submit(s: &zenoh::Session, text: &[u8]) -> Value {
    submit_as(s, CLIENT, text)
}

/// Submits a mission file's text as `client`.
pub fn submit_as(s: &zenoh::Session, client: &str, text: &[u8]) -> Value {
    ask(
        s,
        &keys::submit(client),
        text.to_vec(),
        Duration::from_secs(30),
    )
}

/// Submits the test mission; its id (panics with the answer if it is refused).
pub fn submit_tiny(s: &zenoh::Session) -> String {
    let v = submit(s, &std::fs::read(tiny_mission()).unwrap());
    v["mission_id"]
        .as_str()
        .unwrap_or_else(|| panic!("the test mission was refused: {v}"))
        .to_string()
}

/// Polls the status until `done` (or `failed`), up to `timeout`; the last status.
pub fn wait_done(s: &zenoh::Session, id: &str, timeout: Duration) -> Value {
    let t0 = Instant::now();
    loop {
        let st = ask(
            s,
            &keys::status(CLIENT, id),
            Vec::new(),
            Duration::from_secs(60),
        );
        let state = st["state"].as_str().unwrap_or("");
        if state == "done" || state == "failed" || t0.elapsed() > timeout {
            return st;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The result document of a finished mission.
pub fn result(s: &zenoh::Session, id: &str) -> Value {
    ask(
        s,
        &keys::result(CLIENT, id),
        Vec::new(),
        Duration::from_secs(60),
    )
}

/// Runs `uavmp plan` on a mission file and returns its result.json.
pub fn plan_in_process(mission: &Path, out: &Path) -> Value {
    plan_in_process_with(mission, out, &[])
}

/// `uavmp plan MISSION --out OUT ARGS`'s result.json.
pub fn plan_in_process_with(mission: &Path, out: &Path, args: &[&str]) -> Value {
    let o = Command::new(bin("uavmp"))
        .arg("plan")
        .arg(mission)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .expect("uavmp plan runs");
    assert!(
        o.status.success(),
        "uavmp plan failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap()
}

/// Asserts that two result documents hold the same assignment and the same legs, in the
/// same order, with t_f equal to 1e-9 relative.
pub fn assert_same_plan(a: &Value, b: &Value) {
    assert_eq!(a["assignment"], b["assignment"], "assignments differ");
    let (la, lb) = (a["legs"].as_array().unwrap(), b["legs"].as_array().unwrap());
    assert_eq!(la.len(), lb.len(), "leg counts differ");
    for (x, y) in la.iter().zip(lb) {
        for k in ["uav", "index", "from", "to"] {
            assert_eq!(x[k], y[k], "leg field {k} differs");
        }
        let (tx, ty) = (
            x["trajectory"]["t_f_s"].as_f64().unwrap(),
            y["trajectory"]["t_f_s"].as_f64().unwrap(),
        );
        assert!(
            (tx - ty).abs() <= 1e-9 * tx.abs().max(ty.abs()),
            "t_f of {} → {}: {tx} vs {ty}",
            x["from"],
            x["to"]
        );
        assert_eq!(x["trajectory"]["status"], y["trajectory"]["status"]);
    }
}

/// Legs of a result as (uav, index) pairs: each exactly once, in route order.
pub fn leg_keys(r: &Value) -> Vec<(u64, u64)> {
    r["legs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (l["uav"].as_u64().unwrap(), l["index"].as_u64().unwrap()))
        .collect()
}
