//! The workers: which are served (tokens, the --max-workers limit, quarantine and
//! probation), the leg each one gets next, the job sent and the reply checked before it is
//! stored (docs/protocol.md "What the coordinator checks of a worker's leg").

use super::*;

/// How long a worker's first bad reply keeps it off the queue; each further one doubles it.
pub(crate) const QUARANTINE_FIRST: Duration = Duration::from_secs(30);

pub(crate) const QUARANTINE_MAX: Duration = Duration::from_secs(3600);

/// The most worker tokens remembered (a flood of fake tokens cannot grow memory further).
pub(crate) const MAX_TOKENS: usize = 4096;

/// Jobs in a row a worker may leave unanswered at once (no queryable behind its token)
/// before it is quarantined.
pub(crate) const MAX_UNANSWERED: u32 = 5;

pub(crate) struct Quarantine {
    pub(crate) offences: u32,
    pub(crate) until: Instant,
}

/// Why a worker's reply was not stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rejection {
    /// Garbage, a forged or corrupt leg, or an answer for another job: the worker is
    /// quarantined and the leg's attempt not counted.
    Untrusted,
    /// The worker said it cannot take the job.
    Refused,
}

impl Coordinator {
    pub(crate) fn worker_up(self: &Arc<Self>, w: &str) {
        if let Some(q) = self.quarantine.lock().unwrap().get(w)
            && q.until > Instant::now()
        {
            tracing::info!(
                "coordinator: worker {w} stays in quarantine for {:.0} s more",
                (q.until - Instant::now()).as_secs_f64()
            );
            return;
        }
        let mut ws = self.workers.lock().unwrap();
        if ws.contains_key(w) {
            return;
        }
        if ws.len() >= self.opts.max_workers {
            self.workers_refused.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(
                "coordinator: worker {w} ignored: {} workers are served already (--max-workers)",
                ws.len()
            );
            return;
        }
        tracing::info!("coordinator: worker {w} is up");
        let alive = Arc::new(AtomicBool::new(true));
        ws.insert(w.to_string(), alive.clone());
        let c = self.clone();
        let w = w.to_string();
        std::thread::spawn(move || c.serve_worker(&w, &alive));
    }

    /// Takes a worker that sent garbage or a forged leg off the job queue for a while:
    /// [`QUARANTINE_FIRST`], doubling with every offence up to [`QUARANTINE_MAX`]; then
    /// `admit_waiting` serves it again if its token is still there (on probation: its next
    /// good leg clears its record).
    pub(crate) fn quarantine(&self, w: &str) {
        let backoff = {
            let mut qs = self.quarantine.lock().unwrap();
            let q = qs.entry(w.to_string()).or_insert(Quarantine {
                offences: 0,
                until: Instant::now(),
            });
            q.offences += 1;
            let backoff = QUARANTINE_FIRST
                .saturating_mul(1 << (q.offences - 1).min(16))
                .min(QUARANTINE_MAX);
            q.until = Instant::now() + backoff;
            backoff
        };
        self.worker_down(w);
        tracing::info!(
            "coordinator: worker {w} quarantined after a bad reply, for {:.0} s",
            backoff.as_secs_f64()
        );
    }

    pub(crate) fn worker_down(&self, w: &str) {
        if let Some(alive) = self.workers.lock().unwrap().remove(w) {
            tracing::info!("coordinator: worker {w} is gone");
            alive.store(false, Ordering::SeqCst);
            self.queue_cv.notify_all();
        }
    }

    /// Serves the live tokens that have no place yet and are not in quarantine, while there
    /// is room (run every second, so that a place freed or a quarantine ended is taken).
    pub(crate) fn admit_waiting(self: &Arc<Self>) {
        let waiting: Vec<String> = {
            let ws = self.workers.lock().unwrap();
            if ws.len() >= self.opts.max_workers {
                return;
            }
            let qs = self.quarantine.lock().unwrap();
            let now = Instant::now();
            self.tokens
                .lock()
                .unwrap()
                .iter()
                .filter(|t| !ws.contains_key(*t))
                .filter(|t| qs.get(*t).is_none_or(|q| q.until <= now))
                .take(self.opts.max_workers - ws.len())
                .cloned()
                .collect()
        };
        for t in waiting {
            if self.quarantine.lock().unwrap().contains_key(&t) {
                tracing::info!("coordinator: worker {t} is back on probation");
            }
            self.worker_up(&t);
        }
    }

    /// The next leg that still needs solving, with its job.
    /// Not a leg worker `w` refused before: that one waits for another worker.
    pub(crate) fn next_job(
        &self,
        alive: &AtomicBool,
        host: &str,
        w: &str,
    ) -> Option<(String, u32, LegJob)> {
        let mut q = self.queue.lock().unwrap();
        loop {
            if !alive.load(Ordering::SeqCst) {
                return None;
            }
            let mut refused_here: Vec<(String, String, u32)> = Vec::new();
            let mut found = None;
            while let Some((id, leg)) = q.pop() {
                let mut ms = self.missions.lock().unwrap();
                let Some(e) = ms.get_mut(&id) else { continue };
                if e.state != State::Running || e.done.contains(&leg) {
                    continue;
                }
                if e.refusals
                    .get(&leg)
                    .is_some_and(|r| r.iter().any(|(x, _)| x == w))
                {
                    refused_here.push((e.client.clone(), id, leg));
                    continue;
                }
                let Some(plan) = e.plan.clone() else { continue };
                let Some(l) = plan.legs.get(leg as usize) else {
                    continue;
                };
                let attempt = e.attempts.entry(leg).or_insert(0);
                *attempt += 1;
                if let Err(err) = self.store.put_attempts(&id, &e.attempts) {
                    tracing::warn!("coordinator: cannot store the attempts of {id}: {err}");
                }
                let attempt = e.attempts[&leg];
                let planned = PlannedLeg {
                    uav: l.uav,
                    index: l.index as usize,
                    from: l.from.into(),
                    to: l.to.into(),
                    edge: 0,
                };
                let job = LegJob::new(
                    &id,
                    leg,
                    attempt,
                    &e.text,
                    &planned,
                    &self.opts.guess_name,
                    host,
                );
                found = Some((id, leg, job));
                break;
            }
            for (client, id, leg) in refused_here.into_iter().rev() {
                q.push_front(&client, &id, leg);
            }
            if found.is_some() {
                return found;
            }
            q = self
                .queue_cv
                .wait_timeout(q, Duration::from_millis(500))
                .unwrap()
                .0;
        }
    }

    /// Feeds one worker, one leg at a time, until it goes away.
    pub(crate) fn serve_worker(self: &Arc<Self>, w: &str, alive: &AtomicBool) {
        let key = keys::worker_jobs(w);
        // This thread's own iceoryx2 port (ipc ports are not Send): without one, jobs carry
        // no host id and every trajectory comes back by zenoh.
        let instance = format!("{:x}", std::process::id());
        let local = match TrajSubscriber::create(w, &instance) {
            Ok(s) => Some(s),
            Err(e) => {
                tracing::warn!(
                    "coordinator: no iceoryx2 for worker {w} ({e}); trajectories by zenoh"
                );
                None
            }
        };
        let host = if local.is_some() {
            self.opts.host_id.as_str()
        } else {
            ""
        };
        let mut unanswered = 0;
        while let Some((id, leg, job)) = self.next_job(alive, host, w) {
            let attempt = job.attempt;
            if attempt > self.opts.max_attempts {
                self.fail(
                    &id,
                    format!("leg {leg} was tried {} times without a result", attempt - 1),
                );
                continue;
            }
            let t0 = Instant::now();
            let outcome = self.dispatch(&key, &job, alive);
            match outcome {
                Ok(reply) => {
                    match self.accept(w, &id, leg, reply, local.as_ref()) {
                        Err(Rejection::Untrusted) => {
                            // Garbage is not the leg's fault: it does not count as an attempt.
                            self.undo_attempt(&id, leg);
                            self.quarantine(w);
                            return;
                        }
                        Ok(()) => {
                            unanswered = 0;
                            self.quarantine.lock().unwrap().remove(w);
                        }
                        Err(Rejection::Refused) => {}
                    }
                }
                Err(why) => {
                    // A query that ends at once with no reply never reached a queryable (zenoh
                    // may announce a token before the queryable after a reconnection): it
                    // does not count as an attempt. A token that never answers is no worker.
                    if t0.elapsed() < Duration::from_secs(1) && alive.load(Ordering::SeqCst) {
                        self.undo_attempt(&id, leg);
                        unanswered += 1;
                        if unanswered >= MAX_UNANSWERED {
                            self.requeue_front(&id, leg);
                            tracing::info!(
                                "coordinator: worker {w} answered none of {unanswered} jobs in a row"
                            );
                            self.quarantine(w);
                            return;
                        }
                    }
                    tracing::info!(
                        "coordinator: leg {leg} of {id} on {w}: {why}; dispatching again"
                    );
                    self.requeue_front(&id, leg);
                    self.event(&id, "redispatched", Some(format!("leg {leg}: {why}")));
                    // A worker that is dead but not yet reported gone must not spin.
                    std::thread::sleep(Duration::from_millis(200));
                }
            }
        }
    }

    pub(crate) fn undo_attempt(&self, id: &str, leg: u32) {
        if let Some(a) = self
            .missions
            .lock()
            .unwrap()
            .get_mut(id)
            .and_then(|e| e.attempts.get_mut(&leg))
        {
            *a = a.saturating_sub(1);
        }
    }

    /// One leg job to one worker; `Err` says why it must go to another.
    pub(crate) fn dispatch(
        &self,
        key: &str,
        job: &LegJob,
        alive: &AtomicBool,
    ) -> Result<Vec<u8>, String> {
        let bytes = encode(job).map_err(|e| e.to_string())?;
        let rx = self
            .session
            .get(key)
            .payload(bytes)
            .timeout(self.opts.leg_timeout)
            .wait()
            .map_err(|e| e.to_string())?;
        let t0 = Instant::now();
        loop {
            match rx.recv_timeout(Duration::from_millis(250)) {
                Ok(Some(reply)) => {
                    return match reply.result() {
                        Ok(s) => Ok(s.payload().to_bytes().into_owned()),
                        Err(e) => {
                            let text =
                                String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
                            // zenoh answers a query that outlived its timeout with "Timeout"
                            Err(if text == "Timeout" {
                                "timed out (no answer within --leg-timeout-s)".to_string()
                            } else {
                                format!("error reply: {text}")
                            })
                        }
                    };
                }
                Ok(None) => {
                    if !alive.load(Ordering::SeqCst) {
                        return Err("the worker went away".into());
                    }
                    if t0.elapsed() > self.opts.leg_timeout + Duration::from_secs(2) {
                        return Err("timed out".into());
                    }
                }
                Err(_) => return Err("no reply (worker gone or timed out)".into()),
            }
        }
    }

    /// A worker's reply: stored once if it is the leg asked for, counted and retried if not
    /// (the leg is queued again on every `Err`).
    pub(crate) fn accept(
        &self,
        w: &str,
        id: &str,
        leg: u32,
        bytes: Vec<u8>,
        local: Option<&TrajSubscriber>,
    ) -> Result<(), Rejection> {
        let reject = |why: String, kind: Rejection| {
            self.rejected_internal.fetch_add(1, Ordering::Relaxed);
            tracing::warn!("coordinator: reply of {w} for leg {leg} of {id} rejected: {why}");
            self.requeue_front(id, leg);
            Err(kind)
        };
        let done = match decode::<LegReply>(&bytes) {
            Ok(LegReply::Done(d)) => d,
            Ok(LegReply::Rejected { reason }) => {
                // The same refusal from a second worker is the leg's, not the worker's: it
                // would fail everywhere, so the mission fails with the reason.
                let others: Vec<(String, String)> = {
                    let mut ms = self.missions.lock().unwrap();
                    let Some(e) = ms.get_mut(id) else {
                        return Err(Rejection::Refused);
                    };
                    let r = e.refusals.entry(leg).or_default();
                    if r.iter().any(|(x, _)| x == w) {
                        // Refusing again what it refused before: the worker, not the leg.
                        drop(ms);
                        return reject(
                            format!("worker refused leg {leg} again: {reason}"),
                            Rejection::Untrusted,
                        );
                    }
                    r.push((w.to_string(), reason.clone()));
                    r.clone()
                };
                if others.len() >= 2 {
                    let who: Vec<&str> = others.iter().map(|(x, _)| x.as_str()).collect();
                    self.fail(
                        id,
                        format!(
                            "leg {leg} was refused by workers {}: {reason}",
                            who.join(" and ")
                        ),
                    );
                    return Err(Rejection::Refused);
                }
                // One worker's refusal is not an attempt of the leg.
                self.undo_attempt(id, leg);
                std::thread::sleep(Duration::from_millis(200));
                return reject(format!("worker refused: {reason}"), Rejection::Refused);
            }
            Err(e) => return reject(e.to_string(), Rejection::Untrusted),
        };
        if done.mission_id != id || done.leg != leg {
            return reject(
                format!("answer for leg {} of {}", done.leg, done.mission_id),
                Rejection::Untrusted,
            );
        }
        let leg_json = if done.local {
            let Some(sub) = local else {
                return reject(
                    "a shared-memory reply to a job sent without a host id".into(),
                    Rejection::Untrusted,
                );
            };
            match sub.take(local::mission_hash(id), leg, done.attempt) {
                Ok(Some(t)) => match local::splice(&done.leg_json, &t) {
                    Ok(j) => j,
                    Err(e) => return reject(e.to_string(), Rejection::Untrusted),
                },
                Ok(None) => {
                    return reject(
                        "its trajectory is not in shared memory".into(),
                        Rejection::Untrusted,
                    );
                }
                Err(e) => return reject(e.to_string(), Rejection::Untrusted),
            }
        } else {
            done.leg_json.clone()
        };
        // The worker's word is checked before anything is stored (docs/protocol.md).
        let leg_json = match self.check_leg(id, leg, &leg_json) {
            Ok(j) => j,
            Err(why) => {
                self.refused_by_check.fetch_add(1, Ordering::Relaxed);
                return reject(
                    format!("refused by the coordinator's check: {why}"),
                    Rejection::Untrusted,
                );
            }
        };
        match self.store.put_leg(id, leg, &leg_json) {
            Ok(true) => {}
            Ok(false) => return Ok(()),
            Err(e) => {
                tracing::warn!("coordinator: cannot store leg {leg} of {id}: {e}");
                self.requeue_front(id, leg);
                return Ok(());
            }
        }
        let all = {
            let mut ms = self.missions.lock().unwrap();
            let Some(e) = ms.get_mut(id) else {
                return Ok(());
            };
            e.done.insert(leg);
            e.done.len() == e.legs_total()
        };
        self.event(
            id,
            "leg_done",
            Some(format!("leg {leg} by {w} (attempt {})", done.attempt)),
        );
        if all {
            self.finish(id);
        }
        Ok(())
    }

    /// A worker's leg checked against the mission by this process's own flight of its
    /// controls (`uavmp_pipeline::received`); the leg with the check's figures added as
    /// `coordinator_check`, or why it is forged or corrupt.
    pub(crate) fn check_leg(&self, id: &str, leg: u32, leg_json: &str) -> Result<String, String> {
        let planned = {
            let ms = self.missions.lock().unwrap();
            let e = ms.get(id).ok_or("the mission is gone")?;
            let p = e.plan.as_ref().ok_or("the mission has no plan")?;
            *p.legs.get(leg as usize).ok_or("no such leg")?
        };
        let m = self.mission_of(id)?;
        let check = check_received_leg(
            &m,
            planned.uav,
            planned.index as usize,
            planned.from.into(),
            planned.to.into(),
            leg_json,
        )?;
        let mut v: serde_json::Value = serde_json::from_str(leg_json).map_err(|e| e.to_string())?;
        v["coordinator_check"] = serde_json::to_value(&check).map_err(|e| e.to_string())?;
        tracing::debug!(
            "coordinator: leg {leg} of {id} checked in {:.1} ms (flyable: {})",
            check.check_ms,
            check.flyable
        );
        serde_json::to_string(&v).map_err(|e| e.to_string())
    }
}
