//! A mission's life: planned through the stage processes, its legs queued, stored as they
//! come back, finished into its result document; resumed from the store after a restart.

use super::*;

impl Coordinator {
    pub(crate) fn event(&self, id: &str, event: &str, detail: Option<String>) {
        let Some((client, legs_done, legs_total)) = self
            .missions
            .lock()
            .unwrap()
            .get(id)
            .map(|e| (e.client.clone(), e.done.len(), e.legs_total()))
        else {
            return;
        };
        let ev = Event {
            event: event.into(),
            mission_id: id.into(),
            legs_done,
            legs_total,
            detail,
        };
        let _ = self
            .session
            .put(keys::events(&client, id), json(&ev))
            .wait();
    }

    pub(crate) fn fail(&self, id: &str, reason: String) {
        if let Some(State::Failed(_)) = self.missions.lock().unwrap().get(id).map(|e| &e.state) {
            return;
        }
        tracing::warn!("coordinator: mission {id} failed: {reason}");
        let _ = self.store.put_failed(id, &reason);
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.state = State::Failed(reason.clone());
        }
        self.event(id, "failed", Some(reason));
    }

    /// Stages 1 and 2 of a mission (of its next round in the closed loop), stored, then its
    /// legs queued.
    pub(crate) fn plan(&self, id: &str) {
        let Some((text, prev)) = self
            .missions
            .lock()
            .unwrap()
            .get(id)
            .map(|e| (e.text.clone(), e.plan.clone()))
        else {
            return;
        };
        let m = match parse_mission("stored mission", &text) {
            Ok(m) => m,
            Err(e) => return self.fail(id, e.to_string()),
        };
        let flown = prev
            .as_ref()
            .and_then(|p| p.refine.as_ref())
            .map(|r| r.flown_edges())
            .unwrap_or_default();
        let head = match self.stages_1_2(id, &m, &text, &flown) {
            Ok(h) => h,
            // In the closed loop: no assignment is left without the edges GPM could not fly.
            Err(stages::StageError::Mission(e))
                if prev.as_ref().is_some_and(|p| p.refine.is_some()) =>
            {
                tracing::info!("coordinator: mission {id}: no further round: {e}");
                let mut p = (**prev.as_ref().expect("a plan")).clone();
                if let Some(r) = p.refine.as_mut() {
                    r.stop = Some("no_assignment_without_failed_legs".into());
                }
                if let Err(e) = self.store.put_plan(id, &p) {
                    return self.fail(id, format!("cannot store the plan: {e}"));
                }
                if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
                    e.plan = Some(Arc::new(p));
                    e.state = State::Running;
                }
                return self.finish(id);
            }
            Err(stages::StageError::Mission(e)) => return self.fail(id, e),
            Err(stages::StageError::Transient(why)) => {
                // Tell once per mission, then plan it again in a while; other missions are
                // planned meanwhile.
                if self.waiting.lock().unwrap().insert(id.to_string()) {
                    tracing::info!("coordinator: mission {id} waits: {why}");
                    self.event(id, "waiting", Some(why));
                }
                let tx = self.planner.lock().unwrap().clone();
                let id = id.to_string();
                std::thread::spawn(move || {
                    std::thread::sleep(Duration::from_secs(2));
                    let _ = tx.send(id);
                });
                return;
            }
        };
        self.waiting.lock().unwrap().remove(id);
        let first_round = prev.is_none();
        let stored = match prev.as_deref() {
            Some(p) if p.refine.is_some() => Self::next_round_plan(p, head),
            _ => StoredPlan {
                head: MissionResult {
                    mission: m.name.clone(),
                    assignment: head.assignment,
                    article_assignment: head.article_assignment,
                    legs: Vec::new(),
                    all_legs_converged: false,
                    timings_ms: Timings {
                        edges: head.t_edges_ms,
                        assignment: head.t_assign_ms,
                        legs: 0.0,
                        total: head.t_edges_ms + head.t_assign_ms,
                    },
                    input: Some(m.clone()),
                    refinement: None,
                },
                legs: head.legs,
                refine: m.refine_rounds.map(store::StoredRefine::new),
            },
        };
        if let Err(e) = self.store.put_plan(id, &stored) {
            return self.fail(id, format!("cannot store the plan: {e}"));
        }
        let stored = Arc::new(stored);
        let start = stored.refine.as_ref().map_or(0, |r| r.round_start);
        let n = stored.legs.len() as u32;
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.plan = Some(stored.clone());
            e.state = State::Running;
            if first_round {
                e.started = Instant::now();
            }
        }
        let copied = match self.copy_flown_legs(id, &stored) {
            Ok(c) => c,
            Err(e) => return self.fail(id, e),
        };
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.done.extend(copied.iter().copied());
        }
        let detail = match &stored.refine {
            Some(r) => format!(
                "round {}: {} legs ({} flown in earlier rounds)",
                r.current + 1,
                n - start,
                copied.len()
            ),
            None => format!("{n} legs"),
        };
        self.event(id, "planned", Some(detail));
        let todo: Vec<u32> = (start..n).filter(|k| !copied.contains(k)).collect();
        let none_left = todo.is_empty();
        self.enqueue(id, todo);
        if none_left {
            self.finish(id);
        }
    }

    pub(crate) fn enqueue(&self, id: &str, legs: impl IntoIterator<Item = u32>) {
        let Some(client) = self.client_of(id) else {
            return;
        };
        let mut q = self.queue.lock().unwrap();
        for leg in legs {
            q.push_back(&client, id, leg);
        }
        self.queue_cv.notify_all();
    }

    pub(crate) fn client_of(&self, id: &str) -> Option<String> {
        self.missions
            .lock()
            .unwrap()
            .get(id)
            .map(|e| e.client.clone())
    }

    pub(crate) fn requeue_front(&self, id: &str, leg: u32) {
        let Some(client) = self.client_of(id) else {
            return;
        };
        self.queue.lock().unwrap().push_front(&client, id, leg);
        self.queue_cv.notify_all();
    }

    /// Loads every stored mission: finished ones for status/result, the others resumed.
    pub(crate) fn recover(self: &Arc<Self>) {
        for id in self.store.mission_ids() {
            let Some(text) = self.store.mission(&id) else {
                continue;
            };
            // Missions stored before clients had names belong to the anonymous client.
            let client = self
                .store
                .client(&id)
                .unwrap_or_else(|| keys::ANONYMOUS.to_string());
            if let Some(k) = self.store.key(&id) {
                self.keys
                    .lock()
                    .unwrap()
                    .insert((client.clone(), k), id.clone());
            }
            let plan = self.store.plan(&id).map(Arc::new);
            let done: BTreeSet<u32> = self.store.legs_done(&id).into_iter().collect();
            let state = if self.store.result(&id).is_some() {
                State::Done
            } else if let Some(r) = self.store.failed(&id) {
                State::Failed(r)
            } else if plan.is_some() {
                State::Running
            } else {
                State::Planning
            };
            let total = plan.as_ref().map_or(0, |p| p.legs.len() as u32);
            self.missions.lock().unwrap().insert(
                id.clone(),
                Entry {
                    client,
                    state: state.clone(),
                    text: Arc::new(text),
                    plan,
                    done: done.clone(),
                    attempts: self.store.attempts(&id),
                    refusals: HashMap::new(),
                    parsed: None,
                    started: Instant::now(),
                },
            );
            match state {
                State::Planning => {
                    tracing::info!("coordinator: resuming mission {id} (planning)");
                    let _ = self.planner.lock().unwrap().send(id);
                }
                State::Running => {
                    tracing::info!(
                        "coordinator: resuming mission {id} ({}/{total} legs stored)",
                        done.len()
                    );
                    let plan = self.missions.lock().unwrap()[&id].plan.clone();
                    let copied = plan
                        .map(|p| self.copy_flown_legs(&id, &p))
                        .transpose()
                        .unwrap_or_else(|e| {
                            tracing::warn!("coordinator: mission {id}: {e}");
                            None
                        })
                        .unwrap_or_default();
                    if let Some(e) = self.missions.lock().unwrap().get_mut(&id) {
                        e.done.extend(copied.iter().copied());
                    }
                    let done: BTreeSet<u32> = done.into_iter().chain(copied).collect();
                    let missing: Vec<u32> = (0..total).filter(|k| !done.contains(k)).collect();
                    if missing.is_empty() {
                        self.finish(&id);
                    } else {
                        self.enqueue(&id, missing);
                    }
                }
                _ => {}
            }
        }
    }

    /// The result document from the stored plan and legs, stored, then announced.
    pub(crate) fn finish(&self, id: &str) {
        let (plan, started, text) = {
            let ms = self.missions.lock().unwrap();
            let Some(e) = ms.get(id) else { return };
            if e.state != State::Running {
                return;
            }
            let Some(p) = e.plan.clone() else { return };
            (p, e.started, e.text.clone())
        };
        let fin = if plan.refine.is_some() {
            match self.close_round(id, &plan) {
                Ok(Some(f)) => f,
                Ok(None) => return,
                Err(e) => return self.fail(id, e),
            }
        } else {
            refine::Final {
                legs: 0..plan.legs.len() as u32,
                assignment: plan.head.assignment.clone(),
                refinement: None,
            }
        };
        let mut legs = Vec::with_capacity(fin.legs.len());
        let mut converged = true;
        for k in fin.legs.clone() {
            let Some(text) = self.store.leg(id, k) else {
                return self.fail(id, format!("stored leg {k} is missing"));
            };
            match refine::leg_outcome(&text) {
                Ok((ok, _)) => converged &= ok,
                Err(e) => return self.fail(id, format!("stored leg {k}: {e}")),
            }
            match RawValue::from_string(text) {
                Ok(v) => legs.push(v),
                Err(e) => return self.fail(id, format!("stored leg {k}: {e}")),
            }
        }
        let h = &plan.head;
        let legs_ms = started.elapsed().as_secs_f64() * 1e3;
        let doc = MissionResult {
            mission: h.mission.clone(),
            assignment: fin.assignment,
            article_assignment: h.article_assignment.clone(),
            legs,
            all_legs_converged: converged,
            timings_ms: Timings {
                edges: h.timings_ms.edges,
                assignment: h.timings_ms.assignment,
                legs: legs_ms,
                total: h.timings_ms.edges + h.timings_ms.assignment + legs_ms,
            },
            // A plan stored before results carried their mission gets it from the submission.
            input: h
                .input
                .clone()
                .or_else(|| parse_mission("submission", &text).ok()),
            refinement: fin.refinement,
        };
        let bytes = serde_json::to_vec_pretty(&doc).expect("the result encodes");
        if let Err(e) = self.store.put_result(id, &bytes) {
            return self.fail(id, format!("cannot store the result: {e}"));
        }
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.state = State::Done;
        }
        tracing::info!("coordinator: mission {id} done");
        self.event(id, "done", None);
    }
}
