//! The front door: submissions (validation, idempotency keys, admission) and the answers
//! to status and result queries (docs/protocol.md "Front door").

use super::*;

/// A mission id: `m` and 128 random bits in hex, from the operating system's generator
/// through rand's thread-local CSPRNG — not guessable from other ids, times or pids, and
/// never the same twice after a clock step or a restart.
pub(crate) fn new_id() -> String {
    use rand::RngCore;
    let mut b = [0u8; 16];
    rand::rng().fill_bytes(&mut b);
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!("m{hex}")
}

pub(crate) fn json<T: serde::Serialize>(v: &T) -> Vec<u8> {
    serde_json::to_vec(v).expect("front-door documents encode")
}

/// Why a submission is refused; its JSON answer is [`Refusal::answer`].
#[derive(Debug)]
pub(crate) enum Refusal {
    Empty,
    TooLarge {
        bytes: usize,
    },
    NotUtf8,
    BadIdempotencyKey,
    Invalid(uavmp_model::InputError),
    KeyUsedForAnother {
        key: String,
        id: String,
    },
    BusyClient {
        client: String,
        in_flight: usize,
        limit: usize,
    },
    Busy {
        in_flight: usize,
        limit: usize,
    },
    BusyBytes {
        bytes_in_flight: usize,
        bytes: usize,
        limit: usize,
    },
    Store(std::io::Error),
}

impl Refusal {
    /// The `{"error", ...}` answer: a sentence that names the problem, and the numbers of
    /// a busy answer as fields.
    pub(crate) fn answer(&self) -> Vec<u8> {
        use serde_json::json;
        let v = match self {
            Refusal::Empty => {
                json!({"error": "empty submission: the payload must be a mission file (JSON)"})
            }
            Refusal::TooLarge { bytes } => json!({"error": format!(
                "submission is {bytes} bytes, more than the limit of {MAX_FILE_BYTES_FRONT_DOOR} bytes (4 MiB)"
            )}),
            Refusal::NotUtf8 => json!({"error": "submission is not UTF-8 text"}),
            Refusal::BadIdempotencyKey => json!({"error":
                "the idempotency key (the query's attachment) must be 1-128 characters of A-Z a-z 0-9 _ . - :"
            }),
            Refusal::Invalid(e) => {
                let problems: Vec<_> = e
                    .problems
                    .iter()
                    .map(|p| json!({"path": p.path, "message": p.message}))
                    .collect();
                json!({"error": e.to_string(), "problems": problems})
            }
            Refusal::KeyUsedForAnother { key, id } => json!({"error": format!(
                "idempotency key {key:?} was used for another mission ({id}): use a new key for a changed mission"
            )}),
            Refusal::BusyClient {
                client,
                in_flight,
                limit,
            } => json!({
                "error": format!(
                    "busy: {in_flight} missions of client {client} are planning or running, the limit per client is {limit}; try again when one is done"
                ),
                "busy": true, "client": client, "in_flight": in_flight, "limit": limit,
            }),
            Refusal::Busy { in_flight, limit } => json!({
                "error": format!(
                    "busy: {in_flight} missions are planning or running, the limit is {limit}; try again when one is done"
                ),
                "busy": true, "in_flight": in_flight, "limit": limit,
            }),
            Refusal::BusyBytes {
                bytes_in_flight,
                bytes,
                limit,
            } => json!({
                "error": format!(
                    "busy: the missions planning or running hold {bytes_in_flight} bytes and this one {bytes} more, the limit is {limit} bytes; try again when one is done"
                ),
                "busy": true, "bytes_in_flight": bytes_in_flight, "limit_bytes": limit,
            }),
            Refusal::Store(e) => json!({"error": format!("cannot store the mission: {e}")}),
        };
        json(&v)
    }
}

impl Coordinator {
    pub(crate) fn front_door(
        &self,
        key: &str,
        payload: &[u8],
        idempotency: Option<&[u8]>,
    ) -> Vec<u8> {
        match keys::front_door(key) {
            keys::FrontDoor::Submit { client } => match self.submit(client, payload, idempotency) {
                Ok(id) => json(&SubmitReply { mission_id: id }),
                Err(e) => {
                    self.rejected_submissions.fetch_add(1, Ordering::Relaxed);
                    tracing::debug!("coordinator: submission of {client} refused: {e:?}");
                    e.answer()
                }
            },
            // Another client's mission is answered as one that does not exist: ids are not
            // confirmed to anyone but their owner.
            keys::FrontDoor::Status { client, id } => match self.missions.lock().unwrap().get(id) {
                Some(e) if e.client == client => json(&StatusReply {
                    state: e.state.name().into(),
                    legs_done: e.done.len(),
                    legs_total: e.legs_total(),
                    reason: match &e.state {
                        State::Failed(r) => Some(r.clone()),
                        _ => None,
                    },
                }),
                _ => error_json(&format!("no mission {id} of client {client}")),
            },
            keys::FrontDoor::Result { client, id } => {
                let state = self
                    .missions
                    .lock()
                    .unwrap()
                    .get(id)
                    .filter(|e| e.client == client)
                    .map(|e| e.state.clone());
                match state {
                    Some(State::Done) => self
                        .store
                        .result(id)
                        .unwrap_or_else(|| error_json("the stored result cannot be read")),
                    Some(State::Failed(r)) => error_json(&format!("mission {id} failed: {r}")),
                    Some(s) => error_json(&format!("mission {id} is {}: no result yet", s.name())),
                    None => error_json(&format!("no mission {id} of client {client}")),
                }
            }
            keys::FrontDoor::Unknown => {
                error_json(&format!("{key} is not a uavmp key (see docs/protocol.md)"))
            }
        }
    }

    /// Validates and stores a submission; the new mission's id, or why not. With an
    /// idempotency key (the query's attachment), a submission of the same text under a key
    /// seen before (by the same client) returns that mission's id instead of making a new
    /// mission.
    pub(crate) fn submit(
        &self,
        client: &str,
        payload: &[u8],
        idempotency: Option<&[u8]>,
    ) -> Result<String, Refusal> {
        if payload.is_empty() {
            return Err(Refusal::Empty);
        }
        if payload.len() as u64 > MAX_FILE_BYTES_FRONT_DOOR {
            return Err(Refusal::TooLarge {
                bytes: payload.len(),
            });
        }
        let text = std::str::from_utf8(payload).map_err(|_| Refusal::NotUtf8)?;
        let key = match idempotency.map(std::str::from_utf8) {
            None => None,
            Some(Ok(k)) if keys::valid_idempotency_key(k) => {
                Some((client.to_string(), k.to_string()))
            }
            Some(_) => return Err(Refusal::BadIdempotencyKey),
        };
        parse_mission("submission", text).map_err(Refusal::Invalid)?;
        // One submission at a time past this point, so that two with one key make one mission.
        let _one = self.submitting.lock().unwrap();
        let (in_flight, bytes_in_flight, of_client) = self
            .missions
            .lock()
            .unwrap()
            .values()
            .filter(|e| matches!(e.state, State::Planning | State::Running))
            .fold((0, 0, 0), |(n, b, c), e| {
                (n + 1, b + e.text.len(), c + usize::from(e.client == client))
            });
        if let Some(key) = &key {
            let known = self.keys.lock().unwrap().get(key).cloned();
            if let Some(id) = known {
                let same = self
                    .missions
                    .lock()
                    .unwrap()
                    .get(&id)
                    .is_some_and(|e| e.text.as_str() == text);
                return if same {
                    Ok(id)
                } else {
                    Err(Refusal::KeyUsedForAnother {
                        key: key.1.clone(),
                        id,
                    })
                };
            }
        }
        if of_client >= self.opts.max_missions_per_client {
            return Err(Refusal::BusyClient {
                client: client.to_string(),
                in_flight: of_client,
                limit: self.opts.max_missions_per_client,
            });
        }
        if in_flight >= self.opts.max_missions {
            return Err(Refusal::Busy {
                in_flight,
                limit: self.opts.max_missions,
            });
        }
        // Every mission in flight is held in memory and sent with each of its jobs.
        if bytes_in_flight + text.len() > self.opts.max_inflight_bytes {
            return Err(Refusal::BusyBytes {
                bytes_in_flight,
                bytes: text.len(),
                limit: self.opts.max_inflight_bytes,
            });
        }
        let id = new_id();
        self.store.put_client(&id, client).map_err(Refusal::Store)?;
        if let Some((_, k)) = &key {
            self.store.put_key(&id, k).map_err(Refusal::Store)?;
        }
        self.store.put_mission(&id, text).map_err(Refusal::Store)?;
        self.missions.lock().unwrap().insert(
            id.clone(),
            Entry {
                client: client.to_string(),
                state: State::Planning,
                text: Arc::new(text.to_string()),
                plan: None,
                done: BTreeSet::new(),
                attempts: HashMap::new(),
                refusals: HashMap::new(),
                parsed: None,
                started: Instant::now(),
            },
        );
        if let Some(k) = key {
            self.keys.lock().unwrap().insert(k, id.clone());
        }
        self.event(&id, "accepted", None);
        let _ = self.planner.lock().unwrap().send(id.clone());
        Ok(id)
    }
}
