//! The flight's character in a few numbers, for reports.

use super::*;

/// The flight's character, for reports: the optimal legs dive, ride V_max, climb at the end.
#[derive(Debug, Clone, Copy)]
pub struct LegSummary {
    pub min_altitude_below_start_m: f64,
    pub max_speed_mps: f64,
    pub full_throttle_share: f64,
    pub end_speed_mps: f64,
}

pub(super) fn summarize(leg: &AircraftLeg, d: &Trajectory) -> LegSummary {
    let mut hmin = f64::INFINITY;
    let mut vmax: f64 = 0.0;
    let mut full = 0.0;
    for i in 0..d.t.len() {
        hmin = hmin.min(d.x[i][H]);
        vmax = vmax.max(d.x[i][V]);
        if i + 1 < d.t.len() && d.u[i][2] >= 0.99 {
            full += d.t[i + 1] - d.t[i];
        }
    }
    let tf = d.t[d.t.len() - 1];
    LegSummary {
        min_altitude_below_start_m: leg.start.h - hmin,
        max_speed_mps: vmax,
        full_throttle_share: if tf > 0.0 { full / tf } else { 0.0 },
        end_speed_mps: d.x[d.x.len() - 1][V],
    }
}
