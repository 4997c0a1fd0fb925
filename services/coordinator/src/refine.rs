//! The closed loop in the stack (docs/method.md "Closed-loop assignment", docs/protocol.md
//! "The closed loop"): a mission with `refine_rounds` is planned round after round, as
//! `uavmp plan --refine` does in one process. When every leg of a round is stored the round
//! is closed — its legs' flown t_f (converged and flyable by this process's own check, else
//! "failed") are added to the flown edges and its F under them recorded — and the mission
//! goes back to the planner, whose next assignment job carries the flown edges. Legs of the
//! new round whose edge was flown before are copied from the leg that flew it (its UAV and
//! position rewritten), the others queued. Each round's legs follow the earlier rounds' in
//! the plan's list, so leg numbers (and with them attempts, refusals and iceoryx2 samples)
//! never repeat. Every step is stored before it is acted on, so a restarted coordinator
//! resumes in the round it was in.

use super::*;
use crate::store::{FlownLeg, StoredRefine, StoredRound};
use std::collections::HashMap as Map;
use uavmp_bus::{FlownEdge, WireNode};
use uavmp_pipeline::refine::{RefineRound, Refinement, assign_routes, routes_of};
use uavmp_pipeline::{CostTable, evaluate_routes};

/// What the result document is made of: a range of stored legs, the assignment and the loop's
/// record.
pub(crate) struct Final {
    pub legs: std::ops::Range<u32>,
    pub assignment: uavmp_assign::SolutionOutput,
    pub refinement: Option<Refinement>,
}

type EdgeKey = (WireNode, WireNode, String);

fn key(e: &FlownEdge) -> EdgeKey {
    (e.from, e.to, e.aircraft.clone())
}

/// The aircraft type UAV `uav` flies.
fn aircraft_of(m: &Mission, uav: u32) -> Result<String, String> {
    m.uavs
        .iter()
        .find(|u| u.id == uav)
        .map(|u| u.aircraft.clone())
        .ok_or_else(|| format!("the plan names UAV {uav}, which the mission does not have"))
}

/// A stored leg's verdict: converged by its solver and flyable by this process's own flight
/// of its controls (the solver's word alone no one can check cheaply), and its t_f.
pub(crate) fn leg_outcome(leg_json: &str) -> Result<(bool, f64), String> {
    #[derive(serde::Deserialize)]
    struct Leg {
        trajectory: Traj,
        coordinator_check: Option<Check>,
    }
    #[derive(serde::Deserialize)]
    struct Traj {
        status: String,
        t_f_s: f64,
    }
    #[derive(serde::Deserialize)]
    struct Check {
        flyable: bool,
    }
    let l: Leg = serde_json::from_str(leg_json).map_err(|e| e.to_string())?;
    let ok = l.trajectory.status == "converged" && l.coordinator_check.is_some_and(|c| c.flyable);
    Ok((ok, l.trajectory.t_f_s))
}

/// A stored leg's flown t_f: `leg_outcome`'s when it is good and positive, else None.
fn flown_t_f(leg_json: &str) -> Result<Option<f64>, String> {
    let (ok, t_f) = leg_outcome(leg_json)?;
    Ok((ok && t_f.is_finite() && t_f > 0.0).then_some(t_f))
}

impl StoredRefine {
    pub(crate) fn new(rounds_max: u32) -> StoredRefine {
        StoredRefine {
            rounds_max,
            current: 0,
            round_start: 0,
            flown: Vec::new(),
            history: Vec::new(),
            stop: None,
        }
    }

    /// The flown edges, as the assignment job carries them.
    pub(crate) fn flown_edges(&self) -> Vec<FlownEdge> {
        self.flown.iter().map(|f| f.edge.clone()).collect()
    }

    fn table(&self) -> CostTable<'_> {
        CostTable::from_costs(self.flown.iter().map(|f| {
            (
                f.edge.from.into(),
                f.edge.to.into(),
                f.edge.aircraft.as_str(),
                f.edge.t_f_s,
            )
        }))
    }
}

impl Coordinator {
    /// The mission parsed from its text, once (kept in its entry for later calls).
    pub(crate) fn mission_of(&self, id: &str) -> Result<Arc<Mission>, String> {
        let (text, parsed) = {
            let ms = self.missions.lock().unwrap();
            let e = ms.get(id).ok_or("the mission is gone")?;
            (e.text.clone(), e.parsed.clone())
        };
        if let Some(m) = parsed {
            return Ok(m);
        }
        let m = Arc::new(parse_mission("mission", &text).map_err(|e| e.to_string())?);
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.parsed = Some(m.clone());
        }
        Ok(m)
    }

    /// Stores `plan` and makes it the mission's.
    fn keep_plan(&self, id: &str, plan: StoredPlan) -> Result<Arc<StoredPlan>, String> {
        self.store
            .put_plan(id, &plan)
            .map_err(|e| format!("cannot store the plan: {e}"))?;
        let plan = Arc::new(plan);
        if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
            e.plan = Some(plan.clone());
        }
        Ok(plan)
    }

    /// The plan of the next round: `head` (stages 1–2 under the flown edges) after `prev`.
    pub(crate) fn next_round_plan(prev: &StoredPlan, head: stages::Head) -> StoredPlan {
        let mut r = prev.refine.clone().expect("a refining plan");
        let mut legs = prev.legs.clone();
        r.current += 1;
        r.round_start = legs.len() as u32;
        legs.extend(head.legs);
        StoredPlan {
            head: MissionResult {
                assignment: head.assignment,
                article_assignment: head.article_assignment,
                timings_ms: Timings {
                    edges: head.t_edges_ms,
                    assignment: head.t_assign_ms,
                    legs: 0.0,
                    total: head.t_edges_ms + head.t_assign_ms,
                },
                ..prev.head.clone()
            },
            legs,
            refine: Some(r),
        }
    }

    /// Copies into the current round every leg whose edge an earlier round flew, with its UAV
    /// and position in the route rewritten; the legs now stored. Safe to call again.
    pub(crate) fn copy_flown_legs(&self, id: &str, plan: &StoredPlan) -> Result<Vec<u32>, String> {
        let Some(r) = &plan.refine else {
            return Ok(Vec::new());
        };
        let m = self.mission_of(id)?;
        let by_edge: Map<EdgeKey, u32> = r.flown.iter().map(|f| (key(&f.edge), f.leg)).collect();
        let mut copied = Vec::new();
        for g in r.round_start..plan.legs.len() as u32 {
            let l = plan.legs[g as usize];
            let Some(&from) = by_edge.get(&(l.from, l.to, aircraft_of(&m, l.uav)?)) else {
                continue;
            };
            if self.store.leg(id, g).is_none() {
                let text = self
                    .store
                    .leg(id, from)
                    .ok_or_else(|| format!("stored leg {from} is missing"))?;
                let mut v: serde_json::Value =
                    serde_json::from_str(&text).map_err(|e| format!("stored leg {from}: {e}"))?;
                v["uav"] = l.uav.into();
                v["index"] = l.index.into();
                let text = serde_json::to_string(&v).map_err(|e| e.to_string())?;
                self.store
                    .put_leg(id, g, &text)
                    .map_err(|e| format!("cannot store leg {g}: {e}"))?;
            }
            copied.push(g);
        }
        Ok(copied)
    }

    /// Closes the current round if it is not yet (every leg of the plan is stored), then
    /// decides: `None` when the mission went back to the planner for another round, else what
    /// its result is made of.
    pub(crate) fn close_round(&self, id: &str, plan: &StoredPlan) -> Result<Option<Final>, String> {
        let m = self.mission_of(id)?;
        let mut plan = plan.clone();
        let r = plan.refine.as_mut().expect("a refining plan");
        if r.history.len() as u32 == r.current {
            let before: std::collections::HashSet<EdgeKey> =
                r.flown.iter().map(|f| key(&f.edge)).collect();
            let mut solved = 0;
            for g in r.round_start..plan.legs.len() as u32 {
                let l = plan.legs[g as usize];
                let edge_key = (l.from, l.to, aircraft_of(&m, l.uav)?);
                if before.contains(&edge_key) {
                    continue;
                }
                let text = self
                    .store
                    .leg(id, g)
                    .ok_or_else(|| format!("stored leg {g} is missing"))?;
                let t_f_s = flown_t_f(&text).map_err(|e| format!("stored leg {g}: {e}"))?;
                r.flown.push(FlownLeg {
                    edge: FlownEdge {
                        from: l.from,
                        to: l.to,
                        aircraft: edge_key.2,
                        t_f_s,
                    },
                    leg: g,
                });
                solved += 1;
            }
            let routes = routes_of(&plan.head.assignment);
            let table = r.table();
            let all_flown = plan.legs[r.round_start as usize..].iter().all(|l| {
                aircraft_of(&m, l.uav)
                    .is_ok_and(|ty| table.cost(l.from.into(), l.to.into(), &ty).is_some())
            });
            let objective_flown_s = all_flown
                .then(|| evaluate_routes(&m, &table, &routes).objective)
                .flatten();
            r.history.push(StoredRound {
                summary: RefineRound {
                    routes,
                    objective_assigned_s: plan.head.assignment.objective,
                    objective_flown_s,
                    legs_solved: solved,
                },
                start: r.round_start,
                legs: plan.legs.len() as u32 - r.round_start,
                assignment: plan.head.assignment.clone(),
            });
            let n = r.history.len();
            let text = match objective_flown_s {
                Some(f) => format!("round {n}: F {f:.2} s under flown times, {solved} legs flown"),
                None => format!("round {n}: a leg could not be flown, {solved} legs flown"),
            };
            plan = (*self.keep_plan(id, plan)?).clone();
            tracing::info!("coordinator: mission {id} {text}");
            self.event(id, "round", Some(text));
        }
        let r = plan.refine.as_ref().expect("a refining plan");
        let (last, earlier) = r.history.split_last().expect("a closed round");
        let stop = if let Some(s) = &r.stop {
            s.clone()
        } else if earlier
            .iter()
            .any(|h| h.summary.routes == last.summary.routes)
        {
            "repeated".into()
        } else if r.history.len() as u32 >= r.rounds_max {
            "budget".into()
        } else {
            // Another round: stages 1–2 again, now with the flown edges.
            if let Some(e) = self.missions.lock().unwrap().get_mut(id) {
                e.state = State::Planning;
            }
            let _ = self.planner.lock().unwrap().send(id.to_string());
            return Ok(None);
        };
        // The round with the lowest F under flown times (the first such); one with a failed
        // leg only when no round flew all its legs.
        let chosen = (0..r.history.len())
            .min_by(|&i, &j| {
                let f = |k: usize| {
                    r.history[k]
                        .summary
                        .objective_flown_s
                        .unwrap_or(f64::INFINITY)
                };
                f(i).total_cmp(&f(j)).then(i.cmp(&j))
            })
            .expect("a closed round");
        let h = &r.history[chosen];
        let assignment = if h.summary.objective_flown_s.is_some() {
            assign_routes(&m, &r.table(), &h.summary.routes)
        } else {
            h.assignment.clone()
        };
        Ok(Some(Final {
            legs: h.start..h.start + h.legs,
            assignment,
            refinement: Some(Refinement {
                rounds: r.history.iter().map(|h| h.summary.clone()).collect(),
                chosen_round: chosen,
                stop,
            }),
        }))
    }
}
