//! The start of an interior-point solve: the variables pushed inside their bounds and the
//! equality multipliers' least-squares estimate (both as IPOPT makes them).

use super::kkt::{self, Kkt};
use super::{Point, VarBound, mul_t, norm_inf};
use crate::problem::OcpProblem;
use crate::transcription::Transcription;

/// Moves every variable at least 10⁻² × max(|bound|, 1) (at most 10⁻² of its range) inside
/// its bounds (IPOPT's bound push).
pub(super) fn push_inside(z: &mut [f64], bounds: &[VarBound]) {
    for (v, b) in z.iter_mut().zip(bounds) {
        let range = match (b.lo, b.hi) {
            (Some(l), Some(h)) => h - l,
            _ => f64::INFINITY,
        };
        if let Some(l) = b.lo {
            *v = v.max(l + (1e-2 * l.abs().max(1.0)).min(1e-2 * range));
        }
        if let Some(h) = b.hi {
            *v = v.min(h - (1e-2 * h.abs().max(1.0)).min(1e-2 * range));
        }
    }
}

/// Least-squares equality multipliers larger than this are dropped for zeros (IPOPT's
/// `constr_mult_init_max`).
const LS_MULT_MAX: f64 = 1e3;

/// The KKT system for this solve's pattern, and the equality multipliers y minimising
/// ‖∇f + A_eqᵀy + A_inᵀλ − z_L + z_U‖ with the other multipliers as given: one solve of
/// [I, A_eqᵀ; A_eq, 0] on the pattern of the Newton system (W's entries zero, the
/// inequality rows' weight zero). None when that system cannot be solved or the estimate
/// exceeds `LS_MULT_MAX`.
pub(super) fn least_squares_multipliers<P: OcpProblem>(
    tr: &Transcription<'_, P>,
    z: &[f64],
    at: &Point,
    lam: &[f64],
    zl: &[f64],
    zu: &[f64],
    np: usize,
) -> (Kkt, Option<Vec<f64>>) {
    let rows = &at.rows;
    let (nvar, m_eq, m_in) = (z.len(), rows.m_eq, rows.b.len() - rows.m_eq);
    let zp = vec![0.0; tr.lay.nodes.len() * np];
    let mut w = tr.lagrangian_hessian(z, &vec![0.0; m_eq], &zp, &at.lins, None, 0.0);
    let mut k = Kkt::new(nvar, m_eq, m_in, &w, &rows.a);
    w.v.iter_mut().for_each(|v| *v = 0.0);
    let mut full = vec![0.0; m_eq];
    full.extend_from_slice(lam);
    let a_t_lam = mul_t(&rows.a, &full, nvar);
    let mut rhs: Vec<f64> = (0..nvar)
        .map(|v| -(at.grad[v] + a_t_lam[v] - zl[v] + zu[v]))
        .collect();
    rhs.resize(nvar + m_eq + m_in, 0.0);
    let newton = kkt::Newton {
        w: &w,
        a: &rows.a,
        sigma_z: &vec![1.0; nvar],
        inv_sigma: &vec![1e20; m_in],
    };
    let y = k
        .solve(&newton, &rhs, 0.0, 0.0)
        .map(|(sol, _)| sol[nvar..nvar + m_eq].to_vec())
        .filter(|y| norm_inf(y) <= LS_MULT_MAX);
    (k, y)
}
