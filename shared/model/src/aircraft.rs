//! The aircraft model of docs/specification.md ("Aircraft model"): point-mass dynamics, aerodynamics,
//! ISA troposphere, thrust, and the bounds of the article's Table 1. One set of numbers is
//! used by every stage and every check; a mission may override any of them per aircraft type.

use serde::{Deserialize, Serialize};

/// Physical parameters and bounds of one aircraft type. Angles in radians, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aircraft {
    pub mass_kg: f64,
    pub wing_area_m2: f64,
    pub gravity_mps2: f64,
    /// C_L = cl0 + cl_alpha·α
    pub cl0: f64,
    pub cl_alpha: f64,
    /// C_D = cd0 + k·C_L²
    pub cd0: f64,
    pub k_induced: f64,
    /// Thrust at sea level and full throttle; scales with ρ/ρ₀.
    pub thrust_max_n: f64,
    pub h_min_m: f64,
    pub h_max_m: f64,
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    pub pitch_max_rad: f64,
    pub roll_max_rad: f64,
    pub alpha_min_rad: f64,
    pub alpha_max_rad: f64,
    pub alpha_rate_max_rps: f64,
    pub roll_rate_max_rps: f64,
    pub throttle_min: f64,
    pub throttle_max: f64,
    /// Minimum horizontal turn radius used by the path planner (stage 1).
    pub r_h_m: f64,
    /// Minimum vertical turn radius used by the path planner (stage 1).
    pub r_v_m: f64,
}

pub const RHO0_KGPM3: f64 = 1.225;

impl Default for Aircraft {
    /// docs/specification.md's fixed model.
    fn default() -> Self {
        Aircraft {
            mass_kg: 1300.0,
            wing_area_m2: 1.1,
            gravity_mps2: 9.80665,
            cl0: 0.2,
            cl_alpha: 4.5,
            cd0: 0.02,
            k_induced: 0.1,
            thrust_max_n: 5000.0,
            h_min_m: 2000.0,
            h_max_m: 10000.0,
            speed_min_mps: 180.0,
            speed_max_mps: 300.0,
            pitch_max_rad: 60f64.to_radians(),
            roll_max_rad: 60f64.to_radians(),
            alpha_min_rad: (-6f64).to_radians(),
            alpha_max_rad: 12f64.to_radians(),
            alpha_rate_max_rps: 6f64.to_radians(),
            roll_rate_max_rps: 9f64.to_radians(),
            throttle_min: 0.0,
            throttle_max: 1.0,
            r_h_m: 3000.0,
            r_v_m: 4000.0,
        }
    }
}

/// ISA troposphere density at altitude `h_m` (docs/specification.md: T = 288.15 − 0.0065 h, ρ = ρ₀ (T/288.15)^4.2559).
pub fn air_density(h_m: f64) -> f64 {
    RHO0_KGPM3 * (1.0 - 0.0065 * h_m / 288.15).powf(4.2559)
}

/// The state vector's order, shared by the GPM stage and every output.
pub const STATE_NAMES: [&str; 8] = [
    "x_m",
    "y_m",
    "h_m",
    "speed_mps",
    "pitch_rad",
    "course_rad",
    "alpha_rad",
    "roll_rad",
];
/// The control vector's order.
pub const CONTROL_NAMES: [&str; 3] = ["alpha_rate_rps", "roll_rate_rps", "throttle"];

impl Aircraft {
    /// Time derivative of the state `[x, y, h, V, γ, ψ, α, μ]` under control `[α̇, μ̇, δ]`
    /// (docs/specification.md "Dynamics"; compass course, so ẋ = V cosγ sinψ, ẏ = V cosγ cosψ).
    pub fn state_derivative(&self, s: &[f64; 8], u: &[f64; 3]) -> [f64; 8] {
        let [_, _, h, v, gamma, psi, alpha, mu] = *s;
        let rho = air_density(h);
        let q = 0.5 * rho * v * v;
        let cl = self.cl0 + self.cl_alpha * alpha;
        let cd = self.cd0 + self.k_induced * cl * cl;
        let lift = q * self.wing_area_m2 * cl;
        let drag = q * self.wing_area_m2 * cd;
        let thrust = u[2] * self.thrust_max_n * rho / RHO0_KGPM3;
        let m = self.mass_kg;
        let g = self.gravity_mps2;
        let normal = lift + thrust * alpha.sin();
        [
            v * gamma.cos() * psi.sin(),
            v * gamma.cos() * psi.cos(),
            v * gamma.sin(),
            (thrust * alpha.cos() - drag) / m - g * gamma.sin(),
            (normal * mu.cos() - m * g * gamma.cos()) / (m * v),
            normal * mu.sin() / (m * v * gamma.cos()),
            u[0],
            u[1],
        ]
    }

    /// Radius (m) of the tightest level turn at altitude `h_m`: over the speed range, the
    /// load factor n that both the lift at α_max (with thrust's normal share) and the roll
    /// limit allow, and the radius V²/(g√(n²−1)). An instantaneous figure (drag is not
    /// balanced), so a lower bound of what the aircraft can turn on there; with the default
    /// aircraft 2.3 km at 2 km altitude, 3.0 km at 4.5 km (stage 1's r_h), 4.5 km at 8 km.
    pub fn min_turn_radius_m(&self, h_m: f64) -> f64 {
        let rho = air_density(h_m);
        let cl = self.cl0 + self.cl_alpha * self.alpha_max_rad;
        let weight = self.mass_kg * self.gravity_mps2;
        let thrust_normal = self.thrust_max_n * rho / RHO0_KGPM3 * self.alpha_max_rad.sin();
        let n_roll = 1.0 / self.roll_max_rad.cos();
        const STEPS: usize = 200;
        (0..=STEPS)
            .map(|k| {
                let v = self.speed_min_mps
                    + (self.speed_max_mps - self.speed_min_mps) * k as f64 / STEPS as f64;
                let n = ((0.5 * rho * v * v * self.wing_area_m2 * cl + thrust_normal) / weight)
                    .min(n_roll);
                if n <= 1.0 {
                    f64::INFINITY
                } else {
                    v * v / (self.gravity_mps2 * (n * n - 1.0).sqrt())
                }
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// Per-type overrides in a mission file: every field optional, units in the name, angles
/// in degrees as everywhere in files.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AircraftOverrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wing_area_m2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cl0: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cl_alpha_per_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cd0: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_induced: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_max_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_min_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_max_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_min_mps: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_max_mps: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_min_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_rate_max_deg_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_rate_max_deg_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_h_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_v_m: Option<f64>,
}

impl AircraftOverrides {
    /// Applies the overrides on top of `base`.
    pub fn apply(&self, base: &Aircraft) -> Aircraft {
        let mut a = *base;
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        let set_deg = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v.to_radians();
            }
        };
        set(&mut a.mass_kg, self.mass_kg);
        set(&mut a.wing_area_m2, self.wing_area_m2);
        set(&mut a.cl0, self.cl0);
        set(&mut a.cl_alpha, self.cl_alpha_per_rad);
        set(&mut a.cd0, self.cd0);
        set(&mut a.k_induced, self.k_induced);
        set(&mut a.thrust_max_n, self.thrust_max_n);
        set(&mut a.h_min_m, self.h_min_m);
        set(&mut a.h_max_m, self.h_max_m);
        set(&mut a.speed_min_mps, self.speed_min_mps);
        set(&mut a.speed_max_mps, self.speed_max_mps);
        set_deg(&mut a.pitch_max_rad, self.pitch_max_deg);
        set_deg(&mut a.roll_max_rad, self.roll_max_deg);
        set_deg(&mut a.alpha_min_rad, self.alpha_min_deg);
        set_deg(&mut a.alpha_max_rad, self.alpha_max_deg);
        set_deg(&mut a.alpha_rate_max_rps, self.alpha_rate_max_deg_s);
        set_deg(&mut a.roll_rate_max_rps, self.roll_rate_max_deg_s);
        set(&mut a.r_h_m, self.r_h_m);
        set(&mut a.r_v_m, self.r_v_m);
        a
    }

    /// Each overridden value as (field name, value), for validation messages.
    pub fn fields(&self) -> Vec<(&'static str, f64)> {
        let all = [
            ("mass_kg", self.mass_kg),
            ("wing_area_m2", self.wing_area_m2),
            ("cl0", self.cl0),
            ("cl_alpha_per_rad", self.cl_alpha_per_rad),
            ("cd0", self.cd0),
            ("k_induced", self.k_induced),
            ("thrust_max_n", self.thrust_max_n),
            ("h_min_m", self.h_min_m),
            ("h_max_m", self.h_max_m),
            ("speed_min_mps", self.speed_min_mps),
            ("speed_max_mps", self.speed_max_mps),
            ("pitch_max_deg", self.pitch_max_deg),
            ("roll_max_deg", self.roll_max_deg),
            ("alpha_min_deg", self.alpha_min_deg),
            ("alpha_max_deg", self.alpha_max_deg),
            ("alpha_rate_max_deg_s", self.alpha_rate_max_deg_s),
            ("roll_rate_max_deg_s", self.roll_rate_max_deg_s),
            ("r_h_m", self.r_h_m),
            ("r_v_m", self.r_v_m),
        ];
        all.into_iter()
            .filter_map(|(n, v)| v.map(|v| (n, v)))
            .collect()
    }
}

/// Checks that an aircraft's numbers make sense; each problem as (field, message).
pub fn aircraft_problems(a: &Aircraft) -> Vec<(&'static str, String)> {
    let mut p = Vec::new();
    let positive = [
        ("mass_kg", a.mass_kg),
        ("wing_area_m2", a.wing_area_m2),
        ("cl_alpha_per_rad", a.cl_alpha),
        ("thrust_max_n", a.thrust_max_n),
        ("speed_min_mps", a.speed_min_mps),
        // Angles in the degrees their fields are written in.
        ("pitch_max_deg", a.pitch_max_rad.to_degrees()),
        ("roll_max_deg", a.roll_max_rad.to_degrees()),
        ("alpha_rate_max_deg_s", a.alpha_rate_max_rps.to_degrees()),
        ("roll_rate_max_deg_s", a.roll_rate_max_rps.to_degrees()),
        ("r_h_m", a.r_h_m),
        ("r_v_m", a.r_v_m),
    ];
    for (name, v) in positive {
        if !v.is_finite() {
            p.push((name, format!("{v} is not a finite number")));
        } else if v <= 0.0 {
            // Rounded so that a value in degrees reads as written (-60, not -59.99999999999999).
            let shown = (v * 1e9).round() / 1e9;
            p.push((name, format!("{shown} must be positive")));
        }
    }
    for (name, v) in [
        ("cd0", a.cd0),
        ("k_induced", a.k_induced),
        ("h_min_m", a.h_min_m),
    ] {
        if !v.is_finite() || v < 0.0 {
            p.push((name, format!("{v} must be a finite number ≥ 0")));
        }
    }
    if !a.cl0.is_finite() {
        p.push(("cl0", format!("{} is not a finite number", a.cl0)));
    }
    if !(a.h_max_m > a.h_min_m) || a.h_max_m > 11000.0 {
        p.push((
            "h_max_m",
            format!(
                "{} must exceed h_min_m ({}) and stay in the troposphere (≤ 11000)",
                a.h_max_m, a.h_min_m
            ),
        ));
    }
    if !(a.speed_max_mps > a.speed_min_mps) {
        p.push((
            "speed_max_mps",
            format!(
                "{} must exceed speed_min_mps ({})",
                a.speed_max_mps, a.speed_min_mps
            ),
        ));
    }
    if !(a.alpha_max_rad > a.alpha_min_rad) {
        p.push((
            "alpha_max_deg",
            format!(
                "{} must exceed alpha_min_deg ({})",
                a.alpha_max_rad.to_degrees(),
                a.alpha_min_rad.to_degrees()
            ),
        ));
    }
    let quarter = std::f64::consts::FRAC_PI_2;
    if a.pitch_max_rad >= quarter {
        p.push(("pitch_max_deg", "must be below 90".to_string()));
    }
    if a.roll_max_rad >= quarter {
        p.push(("roll_max_deg", "must be below 90".to_string()));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tightest turn is at the corner speed, where lift at α_max reaches the roll
    /// limit's load factor: V*² = 2(n·W − T sin α_max)/(ρ S C_L(α_max)), r = V*²/(g√(n²−1)).
    #[test]
    fn min_turn_radius_is_the_corner_speed_turn() {
        let ac = Aircraft::default();
        for h in [2000.0, 4500.0, 7000.0] {
            let rho = air_density(h);
            let n: f64 = 1.0 / ac.roll_max_rad.cos();
            let w = ac.mass_kg * ac.gravity_mps2;
            let tn = ac.thrust_max_n * rho / RHO0_KGPM3 * ac.alpha_max_rad.sin();
            let cl = ac.cl0 + ac.cl_alpha * ac.alpha_max_rad;
            let v2 = 2.0 * (n * w - tn) / (rho * ac.wing_area_m2 * cl);
            assert!(v2.sqrt() > ac.speed_min_mps && v2.sqrt() < ac.speed_max_mps);
            let corner = v2 / (ac.gravity_mps2 * (n * n - 1.0).sqrt());
            let r = ac.min_turn_radius_m(h);
            assert!(
                r >= corner * (1.0 - 1e-9) && r < corner * 1.01,
                "h {h}: {r} vs {corner}"
            );
        }
        // Thinner air, wider turns.
        assert!(ac.min_turn_radius_m(8000.0) > ac.min_turn_radius_m(4000.0));
        assert!(ac.min_turn_radius_m(2000.0) < ac.min_turn_radius_m(4500.0));
    }
}
