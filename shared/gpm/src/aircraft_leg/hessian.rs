//! Σᵢ wᵢ ∇²fᵢ of the aircraft's dynamics in closed form (decision 0028): the interior
//! point needs it at every node of every iteration, and by hyper-dual numbers it took one
//! evaluation of the whole model per pair of variables with curvature, each with its sines,
//! cosines and powers. The model is split into parts of few variables — the kinematics
//! K(V, γ, ψ), gravity G(V, γ), thrust less drag E(h, V, α, δ) and the normal force's terms
//! N(h, V, α, δ)·B(V, γ, μ) — and each part's second derivatives are written out by the
//! chain and product rules. Checked against hyper-dual numbers in the tests below.

use super::{ALPHA, GAMMA, H, MU, PSI, V};
use uavmp_model::Aircraft;
use uavmp_model::aircraft::RHO0_KGPM3;

/// The variables with curvature, in this file's order: h, V, γ, ψ, α, μ, δ (throttle).
const VARS: [usize; 7] = [H, V, GAMMA, PSI, ALPHA, MU, 10];
const IH: usize = 0;
const IV: usize = 1;
const IG: usize = 2;
const IP: usize = 3;
const IA: usize = 4;
const IM: usize = 5;
const ID: usize = 6;

/// A symmetric 7 × 7 block over `VARS`.
type Block = [[f64; 7]; 7];

/// Adds the symmetric `v` at (a, b) and (b, a) (once on the diagonal).
fn put(h: &mut Block, a: usize, b: usize, v: f64) {
    h[a][b] += v;
    if a != b {
        h[b][a] += v;
    }
}

/// Σᵢ wᵢ ∂²fᵢ/∂zₐ∂z_b over z = (x, u) (8 states, 3 controls; physical units), row-major
/// 11 × 11 into `out`, for the dynamics of `super::aircraft_dynamics`.
pub fn aircraft_dynamics_hessian(ac: &Aircraft, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) {
    let (h, v, gamma, psi, alpha, mu) = (x[H], x[V], x[GAMMA], x[PSI], x[ALPHA], x[MU]);
    let delta = u[2];
    let (m, g, s) = (ac.mass_kg, ac.gravity_mps2, ac.wing_area_m2);
    let (sg, cg) = gamma.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    let (sm, cm) = mu.sin_cos();
    let mut hb: Block = [[0.0; 7]; 7];

    // Kinematics K = w0 V cγ sψ + w1 V cγ cψ + w2 V sγ.
    let p = w[0] * sp + w[1] * cp;
    let pp = w[0] * cp - w[1] * sp;
    put(&mut hb, IV, IG, -sg * p + w[2] * cg);
    put(&mut hb, IV, IP, cg * pp);
    put(&mut hb, IG, IG, -v * cg * p - w[2] * v * sg);
    put(&mut hb, IG, IP, -v * sg * pp);
    put(&mut hb, IP, IP, -v * cg * p);

    // Gravity G = −w3 g sγ − w4 g cγ / V.
    put(&mut hb, IG, IG, w[3] * g * sg + w[4] * g * cg / v);
    put(&mut hb, IG, IV, -w[4] * g * sg / (v * v));
    put(&mut hb, IV, IV, -2.0 * w[4] * g * cg / (v * v * v));

    // Density and its derivatives in h.
    let c = 0.0065 / 288.15;
    let e = 4.2559;
    let b = 1.0 - c * h;
    let rho = b.powf(e) * RHO0_KGPM3;
    let rho_h = -e * c * rho / b;
    let rho_hh = e * (e - 1.0) * c * c * rho / (b * b);
    let tau = ac.thrust_max_n / RHO0_KGPM3;
    let cl = alpha * ac.cl_alpha + ac.cl0;
    let cd = cl * cl * ac.k_induced + ac.cd0;
    let cd_a = 2.0 * ac.k_induced * cl * ac.cl_alpha;
    let cd_aa = 2.0 * ac.k_induced * ac.cl_alpha * ac.cl_alpha;
    let thrust = delta * tau * rho;

    // Thrust less drag E = (w3/m)(T cα − D), T = δ τ ρ(h), D = ½ ρ V² S C_D(α).
    let k3 = w[3] / m;
    let half_v2s = 0.5 * v * v * s;
    put(
        &mut hb,
        IH,
        IH,
        k3 * (delta * tau * rho_hh * ca - rho_hh * half_v2s * cd),
    );
    put(&mut hb, IH, IV, -k3 * rho_h * v * s * cd);
    put(
        &mut hb,
        IH,
        IA,
        k3 * (-delta * tau * rho_h * sa - rho_h * half_v2s * cd_a),
    );
    put(&mut hb, IH, ID, k3 * tau * rho_h * ca);
    put(&mut hb, IV, IV, -k3 * rho * s * cd);
    put(&mut hb, IV, IA, -k3 * rho * v * s * cd_a);
    put(
        &mut hb,
        IA,
        IA,
        k3 * (-thrust * ca - rho * half_v2s * cd_aa),
    );
    put(&mut hb, IA, ID, -k3 * tau * rho * sa);

    // The normal force's terms F = N·B, N = ½ ρ V² S C_L + δ τ ρ sα (h, V, α, δ),
    // B = (w4 cμ + w5 sμ / cγ) / (m V) (V, γ, μ).
    let n = rho * half_v2s * cl + thrust * sa;
    let mut ng = [0.0; 7];
    ng[IH] = rho_h * half_v2s * cl + delta * tau * rho_h * sa;
    ng[IV] = rho * v * s * cl;
    ng[IA] = rho * half_v2s * ac.cl_alpha + thrust * ca;
    ng[ID] = tau * rho * sa;
    let mut nh: Block = [[0.0; 7]; 7];
    put(
        &mut nh,
        IH,
        IH,
        rho_hh * half_v2s * cl + delta * tau * rho_hh * sa,
    );
    put(&mut nh, IH, IV, rho_h * v * s * cl);
    put(
        &mut nh,
        IH,
        IA,
        rho_h * half_v2s * ac.cl_alpha + delta * tau * rho_h * ca,
    );
    put(&mut nh, IH, ID, tau * rho_h * sa);
    put(&mut nh, IV, IV, rho * s * cl);
    put(&mut nh, IV, IA, rho * v * s * ac.cl_alpha);
    put(&mut nh, IA, IA, -thrust * sa);
    put(&mut nh, IA, ID, tau * rho * ca);
    let q = w[4] * cm + w[5] * sm / cg;
    let q_g = w[5] * sm * sg / (cg * cg);
    let q_m = -w[4] * sm + w[5] * cm / cg;
    let q_gg = w[5] * sm * (cg * cg + 2.0 * sg * sg) / (cg * cg * cg);
    let q_gm = w[5] * cm * sg / (cg * cg);
    let q_mm = -w[4] * cm - w[5] * sm / cg;
    let mv = m * v;
    let bv = q / mv;
    let mut bg = [0.0; 7];
    bg[IV] = -q / (mv * v);
    bg[IG] = q_g / mv;
    bg[IM] = q_m / mv;
    let mut bh: Block = [[0.0; 7]; 7];
    put(&mut bh, IV, IV, 2.0 * q / (mv * v * v));
    put(&mut bh, IV, IG, -q_g / (mv * v));
    put(&mut bh, IV, IM, -q_m / (mv * v));
    put(&mut bh, IG, IG, q_gg / mv);
    put(&mut bh, IG, IM, q_gm / mv);
    put(&mut bh, IM, IM, q_mm / mv);
    for a in 0..7 {
        for b in 0..7 {
            hb[a][b] += nh[a][b] * bv + ng[a] * bg[b] + ng[b] * bg[a] + n * bh[a][b];
        }
    }

    let dim = 11;
    out[..dim * dim].fill(0.0);
    for (a, &ga) in VARS.iter().enumerate() {
        for (b, &gb) in VARS.iter().enumerate() {
            out[ga * dim + gb] = hb[a][b];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft_leg::aircraft_dynamics;
    use num_dual::HyperDual64;

    /// Every entry against one hyper-dual evaluation of Σ wᵢ fᵢ per pair, at states spread
    /// over the flight envelope (climbing, diving, banked both ways, α at both bounds) and
    /// random weights; a fixed seed.
    #[test]
    fn matches_hyper_dual_numbers() {
        let ac = Aircraft::default();
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let lerp = |lo: f64, hi: f64, r: f64| lo + (hi - lo) * r;
            let x = [
                lerp(-5e4, 5e4, rnd()),
                lerp(-5e4, 5e4, rnd()),
                lerp(ac.h_min_m, ac.h_max_m, rnd()),
                lerp(ac.speed_min_mps, ac.speed_max_mps, rnd()),
                lerp(-ac.pitch_max_rad, ac.pitch_max_rad, rnd()),
                lerp(-7.0, 7.0, rnd()),
                lerp(ac.alpha_min_rad, ac.alpha_max_rad, rnd()),
                lerp(-ac.roll_max_rad, ac.roll_max_rad, rnd()),
            ];
            let u = [lerp(-0.1, 0.1, rnd()), lerp(-0.5, 0.5, rnd()), rnd()];
            let w: Vec<f64> = (0..8).map(|_| lerp(-3.0, 3.0, rnd())).collect();
            let mut ours = vec![0.0; 121];
            aircraft_dynamics_hessian(&ac, &x, &u, &w, &mut ours);
            for a in 0..11 {
                for b in 0..11 {
                    let z: Vec<HyperDual64> = x
                        .iter()
                        .chain(&u)
                        .enumerate()
                        .map(|(i, &v)| {
                            let mut d = HyperDual64::from(v);
                            if i == a {
                                d.eps1 = 1.0;
                            }
                            if i == b {
                                d.eps2 = 1.0;
                            }
                            d
                        })
                        .collect();
                    let mut f = [HyperDual64::from(0.0); 8];
                    aircraft_dynamics(&ac, &z[..8], &z[8..], &mut f);
                    let ad: f64 = f.iter().zip(&w).map(|(f, w)| f.eps1eps2 * w).sum();
                    let got = ours[a * 11 + b];
                    assert!(
                        (got - ad).abs() <= 1e-9 * ad.abs().max(1e-6),
                        "∂²/∂z{a}∂z{b}: {got:e} against the hyper-duals' {ad:e} at x {x:?}, u {u:?}"
                    );
                }
            }
        }
    }
}
