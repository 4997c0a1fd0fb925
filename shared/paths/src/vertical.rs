//! The vertical profile of a CBC path (docs/specification.md stage 1, "Vertical plane"): in the (s, h)
//! plane, s the horizontal arc length, an arc of radius R_v from γ₀ to γ_m, a straight climb
//! or descent at γ_m and an arc from γ_m to γ₁, with |γ| ≤ γ_max. The altitude reached is
//! monotone in γ_m (dH/dγ_m = s_m / cos²γ_m), so γ_m is found by safeguarded Newton.

/// The solved profile over a horizontal length `length_h_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalProfile {
    pub h0: f64,
    pub gamma0: f64,
    pub gamma_m: f64,
    pub gamma1: f64,
    pub r_v: f64,
    /// Horizontal lengths of the first arc, the straight part and the last arc.
    pub s_arcs: [f64; 2],
    pub s_line: f64,
}

/// Why no profile fits the given horizontal length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VerticalError {
    /// The altitude change needs at least this much horizontal length at |γ| ≤ γ_max.
    TooShort { min_length_h_m: f64 },
}

/// Horizontal and vertical extent of an arc of radius `r` from γa to γb.
#[inline]
fn arc(r: f64, ga: f64, gb: f64) -> (f64, f64) {
    let ds = r * (gb.sin() - ga.sin()).abs();
    let dh = r * (gb - ga).signum() * (ga.cos() - gb.cos());
    (ds, dh)
}

impl VerticalProfile {
    /// Solves for γ_m so that the profile joins (0, h0, γ0) to (L, h1, γ1).
    pub fn solve(
        length_h_m: f64,
        h0: f64,
        gamma0: f64,
        h1: f64,
        gamma1: f64,
        r_v: f64,
        gamma_max: f64,
    ) -> Result<Self, VerticalError> {
        let dh = h1 - h0;
        let eval = |g: f64| {
            let (s1, h1a) = arc(r_v, gamma0, g);
            let (s2, h2a) = arc(r_v, g, gamma1);
            let s_line = length_h_m - s1 - s2;
            (h1a + h2a + s_line * g.tan(), s_line, s1, s2)
        };
        // s_line ≥ 0 holds on an interval [g_lo, g_hi] of γ_m (closed forms below); H is
        // increasing there, so a profile exists iff H(g_lo) ≤ dh ≤ H(g_hi).
        let (sin0, sin1) = (gamma0.sin(), gamma1.sin());
        let transition = r_v * (sin1 - sin0).abs();
        let need_at = |g: f64| {
            let (s1, h1a) = arc(r_v, gamma0, g);
            let (s2, h2a) = arc(r_v, g, gamma1);
            let need = s1 + s2 + ((dh - h1a - h2a) / g.tan()).max(0.0);
            VerticalError::TooShort {
                min_length_h_m: need.max(length_h_m * (1.0 + 1e-9)),
            }
        };
        if length_h_m < transition {
            return Err(VerticalError::TooShort {
                min_length_h_m: transition * (1.0 + 1e-9),
            });
        }
        let g_hi = {
            let s = 0.5 * (length_h_m / r_v + sin0 + sin1);
            if s >= gamma_max.sin() {
                gamma_max
            } else {
                s.asin()
            }
        };
        let g_lo = {
            let s = 0.5 * (-length_h_m / r_v + sin0 + sin1);
            if s <= -gamma_max.sin() {
                -gamma_max
            } else {
                s.asin()
            }
        };
        if dh > eval(g_hi).0 {
            return Err(need_at(gamma_max));
        }
        if dh < eval(g_lo).0 {
            return Err(need_at(-gamma_max));
        }
        // H(g) is increasing while s_line ≥ 0; bracket [lo, hi] with H(lo) ≤ dh ≤ H(hi).
        let (mut lo, mut hi) = (g_lo, g_hi);
        let mut g = (dh / length_h_m.max(1e-9)).atan().clamp(lo, hi);
        for _ in 0..60 {
            let (h, s_line, _, _) = eval(g);
            let f = h - dh;
            if f.abs() <= 1e-9 * (1.0 + dh.abs()) {
                break;
            }
            if f > 0.0 {
                hi = g;
            } else {
                lo = g;
            }
            let c = g.cos();
            let deriv = s_line / (c * c);
            let newton = g - f / deriv;
            g = if deriv > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
        }
        let (_, s_line, s1, s2) = eval(g);
        Ok(VerticalProfile {
            h0,
            gamma0,
            gamma_m: g,
            gamma1,
            r_v,
            s_arcs: [s1, s2],
            s_line,
        })
    }

    pub fn length_h(&self) -> f64 {
        self.s_arcs[0] + self.s_line + self.s_arcs[1]
    }

    /// Length flown in 3D.
    pub fn length_3d(&self) -> f64 {
        self.r_v * ((self.gamma_m - self.gamma0).abs() + (self.gamma1 - self.gamma_m).abs())
            + self.s_line / self.gamma_m.cos()
    }

    /// Altitude and flight-path angle at horizontal arc length `s`.
    pub fn at(&self, s: f64) -> (f64, f64) {
        let s = s.clamp(0.0, self.length_h());
        let r = self.r_v;
        // Within an arc from γa towards γb, sin γ moves linearly with s: sin γ = sin γa ± s/r.
        let on_arc = |s: f64, ga: f64, gb: f64| {
            let dir = (gb - ga).signum();
            let sg = (ga.sin() + dir * s / r).clamp(-1.0, 1.0);
            let g = sg.asin();
            let (_, dh) = arc(r, ga, g);
            (dh, g)
        };
        let [s1, s2] = self.s_arcs;
        if s <= s1 {
            let (dh, g) = on_arc(s, self.gamma0, self.gamma_m);
            return (self.h0 + dh, g);
        }
        let (_, dh1) = arc(r, self.gamma0, self.gamma_m);
        if s <= s1 + self.s_line {
            return (self.h0 + dh1 + (s - s1) * self.gamma_m.tan(), self.gamma_m);
        }
        let base = self.h0 + dh1 + self.s_line * self.gamma_m.tan();
        let (dh, g) = on_arc((s - s1 - self.s_line).min(s2), self.gamma_m, self.gamma1);
        (base + dh, g)
    }

    /// Lowest altitude on the profile.
    pub fn min_altitude(&self) -> f64 {
        let ends = [
            0.0,
            self.s_arcs[0],
            self.s_arcs[0] + self.s_line,
            self.length_h(),
        ];
        // γ is monotone on each arc and constant on the line: the extremes lie at the joints
        // or where γ crosses zero inside an arc.
        let mut m = f64::INFINITY;
        for s in ends {
            m = m.min(self.at(s).0);
        }
        for (ga, gb, s0, len) in [
            (self.gamma0, self.gamma_m, 0.0, self.s_arcs[0]),
            (
                self.gamma_m,
                self.gamma1,
                self.s_arcs[0] + self.s_line,
                self.s_arcs[1],
            ),
        ] {
            if ga * gb < 0.0 {
                let s_cross = self.r_v * ga.sin().abs();
                if s_cross <= len {
                    m = m.min(self.at(s0 + s_cross).0);
                }
            }
        }
        m
    }
}
